// A checkerboard: floor picks the cell, mod(cell.x + cell.y, 2) its colour.
// dirax: size 64 64
const float TILES = 4.0;             // dirax: param 1 10
const vec2 OFFSET = vec2(0.1, 0.2);  // dirax: param -1 1
const vec3 LIGHT = vec3(0.95, 0.9, 0.8);  // dirax: param 0 1

void mainImage(out vec4 fragColor, in vec2 fragCoord) {
    vec2 uv = fragCoord / iResolution.y + OFFSET;
    vec2 cell = floor(uv * TILES);
    float checker = mod(cell.x + cell.y, 2.0);
    vec3 col = checker > 0.5 ? LIGHT : vec3(0.15, 0.2, 0.3);
    fragColor = vec4(col, 1.0);
}
