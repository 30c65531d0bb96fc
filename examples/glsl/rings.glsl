// Concentric rings drawn in a loop: continue skips one ring, an inout parameter gathers
// the colour, an early return leaves pixels far from a ring alone.
// dirax: size 64 64
const vec2 CENTER = vec2(0.1, -0.1);  // dirax: param -1 1
const float WIDTH = 0.05;             // dirax: param 0.01 0.12
#define RINGS 5

void addRing(inout vec3 col, vec2 p, float r, vec3 ink) {
    float d = abs(length(p) - r);
    if (d > WIDTH) return;
    col = mix(col, ink, 1.0 - d / WIDTH);
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 p = (2.0 * fragCoord - iResolution.xy) / iResolution.y - CENTER;
    vec3 col = vec3(0.05);
    for (int i = 1; i <= RINGS; i++) {
        if (i == 3) continue;
        float r = 0.17 * float(i);
        addRing(col, p, r, vec3(0.3 + 0.1 * float(i), 0.6, 1.0 - 0.15 * float(i)));
    }
    col.rb *= 0.9;
    fragColor = vec4(col, 1.0);
}
