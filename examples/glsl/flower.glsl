// A polar flower: the petal edge is a cosine of the angle atan(y, x).
// dirax: size 64 64
#define PETALS 5.0
const float RADIUS = 0.55;  // dirax: param 0.1 0.9
const float DEPTH = 0.2;    // dirax: param 0 0.5
const float TWIST = 0.3;    // dirax: param -3.2 3.2

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 p = (2.0 * fragCoord - iResolution.xy) / iResolution.y;
    float a = atan(p.y, p.x);
    float r = length(p);
    float edge = RADIUS + DEPTH * cos(PETALS * a + TWIST);
    vec3 col = vec3(0.1, 0.1, 0.2);
    if (r < edge) {
        col = mix(vec3(1.0, 0.8, 0.2), vec3(0.9, 0.2, 0.4), r / edge);
    } else if (r < edge + 0.05) {
        col = vec3(0.3, 0.6, 0.3);
    }
    fragColor = vec4(col, 1.0);
}
