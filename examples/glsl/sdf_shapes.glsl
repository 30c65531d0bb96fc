// SDF shapes: a disc and a box, joined with min and anti-aliased with smoothstep.
// dirax: size 64 64
const vec2 CENTER = vec2(-0.35, 0.1);   // dirax: param -1 1
const float RADIUS = 0.4;               // dirax: param 0.05 0.9
const vec2 BOX = vec2(0.3, 0.2);        // dirax: param 0.05 0.6
const vec3 INK = vec3(0.9, 0.35, 0.2);  // dirax: param 0 1
#define EDGE 0.03

float sdCircle(vec2 p, float r) {
    return length(p) - r;
}

float sdBox(in vec2 p, in vec2 b) {
    vec2 d = abs(p) - b;
    return length(max(d, 0.0)) + min(max(d.x, d.y), 0.0);
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 uv = (2.0 * fragCoord - iResolution.xy) / iResolution.y;
    float d = min(sdCircle(uv - CENTER, RADIUS), sdBox(uv - vec2(0.4, -0.25), BOX));
    float shape = 1.0 - smoothstep(-EDGE, EDGE, d);
    vec3 col = mix(vec3(0.1, 0.12, 0.15), INK, shape);
    fragColor = vec4(col, 1.0);
}
