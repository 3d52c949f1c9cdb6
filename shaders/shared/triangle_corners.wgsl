// The one read of a triangle's world corners (3 x vec4 per triangle, `w` = 1, written by
// `triangle_setup.wgsl`). Their buffer may be larger than one storage binding, so it is bound
// as two windows of one buffer (`kernel::WINDOWED`): `triangle_vertices` holds the first
// triangles, whole, and `triangle_vertices_high` the rest. Importers declare both.

#import "shared/windows.wgsl"

// Corner `k` (0..3) of triangle `t`.
fn triangle_corner(t: u32, k: u32) -> vec4<f32> {
    let first = arrayLength(&triangle_vertices) / 3u;
    if !WINDOWS_SPLIT || t < first {
        return triangle_vertices[3u * t + k];
    }
    return triangle_vertices_high[3u * (t - first) + k];
}
