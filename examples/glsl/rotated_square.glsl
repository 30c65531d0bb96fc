// A rotated square with iso-lines: a mat2 rotation, a function with an out parameter, ?:.
// dirax: size 64 64
const float ANGLE = 0.5;                // dirax: param -1.6 1.6
const float HALF = 0.45;                // dirax: param 0.1 0.8
const vec3 TINT = vec3(0.2, 0.7, 0.4);  // dirax: param 0 1

mat2 rotate(float a) {
    float c = cos(a), s = sin(a);
    return mat2(c, -s, s, c);
}

float square(vec2 p, float h, out float inside) {
    vec2 q = abs(p);
    float d = max(q.x, q.y) - h;
    inside = d < 0.0 ? 1.0 : 0.0;
    return d;
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 p = (2.0 * fragCoord - iResolution.xy) / iResolution.y;
    p = rotate(ANGLE) * p;
    float inside;
    float d = square(p, HALF, inside);
    vec3 col = mix(vec3(0.95, 0.93, 0.9), TINT, inside);
    col *= 0.8 + 0.2 * cos(40.0 * d);
    fragColor = vec4(col, 1.0);
}
