// A ray-marched sphere: a sphere-tracing loop that breaks on a hit, diffuse light.
// dirax: size 64 64
const vec3 SPHERE = vec3(0.1, -0.1, 0.0);  // dirax: param -1 1
const float RADIUS = 0.7;                  // dirax: param 0.2 1.2
const vec3 LIGHT = vec3(0.6, 0.7, -0.5);   // dirax: param -1 1
#define STEPS 6

float map(vec3 p) {
    return length(p - SPHERE) - RADIUS;
}

// the gradient of the SDF by forward differences (Shadertoy's usual normal)
vec3 normalAt(vec3 p) {
    vec2 e = vec2(0.001, 0.0);
    float d = map(p);
    return normalize(vec3(map(p + e.xyy) - d, map(p + e.yxy) - d, map(p + e.yyx) - d));
}

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 uv = (2.0 * fragCoord - iResolution.xy) / iResolution.y;
    vec3 ro = vec3(0.0, 0.0, -2.5);
    vec3 rd = normalize(vec3(uv, 1.5));
    float t = 0.0;
    bool hit = false;
    for (int i = 0; i < STEPS; i++) {
        float d = map(ro + rd * t);
        if (d < 0.01) {
            hit = true;
            break;
        }
        t += d;
        if (t > 6.0) break;
    }
    vec3 col = vec3(0.05, 0.07, 0.1);
    if (hit) {
        vec3 n = normalAt(ro + rd * t);
        float diffuse = max(dot(n, normalize(LIGHT)), 0.0);
        col = vec3(0.2, 0.5, 0.9) * (0.15 + 0.85 * diffuse);
    }
    fragColor = vec4(col, 1.0);
}
