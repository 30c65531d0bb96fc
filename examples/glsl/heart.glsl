// A heart: the implicit curve (x^2 + y^2 - 1)^3 - x^2 y^3 < 0, scaled and moved.
// dirax: size 64 64
const float SCALE = 0.7;                // dirax: param 0.3 1.5
const vec2 CENTER = vec2(0.0, 0.05);    // dirax: param -1 1
const vec3 COLOR = vec3(0.9, 0.1, 0.2); // dirax: param 0 1

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 p = (2.0 * fragCoord - iResolution.xy) / iResolution.y;
    p = (p - CENTER) / SCALE;
    p.y *= 1.2;
    float a = p.x * p.x + p.y * p.y - 1.0;
    float h = a * a * a - p.x * p.x * p.y * p.y * p.y;
    vec3 col = h < 0.0 ? COLOR : vec3(1.0, 0.92, 0.92);
    fragColor = vec4(col, 1.0);
}
