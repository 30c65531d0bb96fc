// A cosine palette (a + b cos(2 pi (c t + d))) mixed across the picture.
// dirax: size 64 64
const vec3 A = vec3(0.5, 0.5, 0.5);
const vec3 B = vec3(0.5, 0.5, 0.5);
const vec3 FREQ = vec3(1.0, 1.0, 1.0);     // dirax: param 0.2 2
const vec3 PHASE = vec3(0.0, 0.33, 0.67);  // dirax: param 0 1
const float BLEND = 0.3;                   // dirax: param 0 1

vec3 palette(float t) {
    return A + B * cos(6.28318 * (FREQ * t + PHASE));
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 uv = fragCoord / iResolution.xy;
    vec3 col = mix(palette(uv.x), palette(uv.y + 0.5), BLEND);
    fragColor = vec4(col, 1.0);
}
