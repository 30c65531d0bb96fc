// ok: exported by dirax (shadertoy flavour)
// Paste into the Image tab of a new shader on shadertoy.com.
// layout: 256x256 pixels; x right, y down, pixel centres at +0.5
const vec2 DX_LAYOUT = vec2(256.0, 256.0);

const float p_a = 0.5;  // a, range [0, 1]

// Edit this function to animate the picture. `color` is the program's colour (before
// it is clamped to [0, 1]), `pos` the pixel centre in layout pixels (x right, y down) and
// `t` the time in seconds (iTime). The parameters above can be read here too.
vec4 animate(vec4 color, vec2 pos, float t) {
    return color;
}

// the colour as `dirax render` writes it: NaN -> 0, then clamped to [0, 1]
vec4 dx_display(vec4 color) {
    return mix(clamp(color, 0.0, 1.0), vec4(0.0), isnan(color));
}

// the program, evaluated at one pixel
vec4 dx_program(vec2 pos) {
    return vec4(vec3(((pos.x < (p_a * 8.0)) ? 1.0 : 0.0)), 1.0);
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    // fragCoord has y up; the program's y grows downwards
    vec2 pixel = vec2(fragCoord.x, iResolution.y - fragCoord.y);
    vec2 pos = pixel * (DX_LAYOUT / iResolution.xy);
    vec4 color = animate(dx_program(pos), pos, iTime);
    fragColor = dx_display(color);
}
