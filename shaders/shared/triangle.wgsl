// Triangles as the tracers see them: the Woop unit-triangle transform and its setup, written
// out component by component exactly as `reference::intersect::TriangleTransform::new`.

#import "shared/vector.wgsl"

const F32_MAX: f32 = 3.40282347e38;
// `triangle_flags` bits.
const TRIANGLE_DOUBLE_SIDED: u32 = 1u;
const TRIANGLE_VALID: u32 = 2u;

struct TriangleTransform {
    rows: array<vec4<f32>, 3>,
}

fn never_hit() -> TriangleTransform {
    return TriangleTransform(array<vec4<f32>, 3>(vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0)));
}

fn finite_row(row: vec4<f32>) -> bool {
    return all(abs(row) <= vec4<f32>(F32_MAX));
}

// The inverse of [e1 e2 n | v0]: rows (e2 x n)/det, (n x e1)/det, n/det with det = n.n, each
// with w = -row.v0; all zero (never hit) for zero-area, non-finite or overflowing triangles.
fn triangle_transform(v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>) -> TriangleTransform {
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let n = cross3(e1, e2);
    let det = dot3(n, n);
    if !(det > 0.0 && det <= F32_MAX) {
        return never_hit();
    }
    let inv_det = 1.0 / det;
    let r0 = cross3(e2, n) * inv_det;
    let r1 = cross3(n, e1) * inv_det;
    let r2 = n * inv_det;
    let rows = array<vec4<f32>, 3>(
        vec4<f32>(r0, -dot3(r0, v0)),
        vec4<f32>(r1, -dot3(r1, v0)),
        vec4<f32>(r2, -dot3(r2, v0)),
    );
    if !(finite_row(rows[0]) && finite_row(rows[1]) && finite_row(rows[2])) {
        return never_hit();
    }
    return TriangleTransform(rows);
}

// Not the all-zero transform.
fn triangle_is_hittable(t: TriangleTransform) -> bool {
    let zero = vec4<f32>(0.0);
    return any(t.rows[0] != zero) || any(t.rows[1] != zero) || any(t.rows[2] != zero);
}
