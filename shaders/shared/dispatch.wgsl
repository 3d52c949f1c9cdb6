// Dispatch sizes: counts beyond 65535 workgroups fold into 2D (x * y >= count), and kernels
// recover their linear workgroup id, skipping the excess. Mirrors `gpu::fold_dispatch`.

const MAX_WORKGROUPS_PER_DIMENSION: u32 = 65535u;

// ceil(a / b) without the overflow of (a + b - 1) / b near 2^32.
fn div_ceil(a: u32, b: u32) -> u32 {
    return a / b + select(0u, 1u, a % b != 0u);
}

fn fold_dispatch(workgroups: u32) -> vec3<u32> {
    if workgroups <= MAX_WORKGROUPS_PER_DIMENSION {
        return vec3<u32>(workgroups, 1u, 1u);
    }
    let y = div_ceil(workgroups, MAX_WORKGROUPS_PER_DIMENSION);
    return vec3<u32>(div_ceil(workgroups, y), y, 1u);
}

fn linear_workgroup_id(id: vec3<u32>, count: vec3<u32>) -> u32 {
    return id.x + id.y * count.x;
}
