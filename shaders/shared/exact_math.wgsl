// Products rounded on their own, as the CPU rounds them. WGSL cannot forbid contracting
// `a * b + c` into a fused multiply-add, and drivers do it (llvmpipe does), which changes the
// rounding. So every product that feeds a sum passes through an integer OR with a zero the
// compiler cannot see: each kernel copies `contraction_guard` (0) from its uniform first.

var<private> contraction_guard: u32;

fn mul(a: f32, b: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(a * b) | contraction_guard);
}

fn mul3(v: vec3<f32>, s: f32) -> vec3<f32> {
    return bitcast<vec3<f32>>(bitcast<vec3<u32>>(v * s) | vec3<u32>(contraction_guard));
}

// (a.x*b.x + a.y*b.y) + a.z*b.z, the CPU's `dot3`.
fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return mul(a.x, b.x) + mul(a.y, b.y) + mul(a.z, b.z);
}

fn cross3(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(
        mul(a.y, b.z) - mul(a.z, b.y),
        mul(a.z, b.x) - mul(a.x, b.z),
        mul(a.x, b.y) - mul(a.y, b.x),
    );
}

// row.xyz . p + row.w, summed left to right (the CPU's `plane3`).
fn plane3(row: vec4<f32>, p: vec3<f32>) -> f32 {
    return mul(row.x, p.x) + mul(row.y, p.y) + mul(row.z, p.z) + row.w;
}

// `x` itself, through the same guard: an intermediate no optimiser may fold into its
// neighbours (Dekker's splitting relies on `c - (c - a)` being evaluated as written).
fn exact(x: f32) -> f32 {
    return bitcast<f32>(bitcast<u32>(x) | contraction_guard);
}
