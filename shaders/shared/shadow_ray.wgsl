// Shadow rays, operation for operation as `reference::shadow` (see its docs): the surface
// point interpolated from the triangle's corners, Wächter & Binder's offset origin, which
// lights reach a point, and the any-hit test towards the light. `ShadowParams` is the light
// that the fit, reorder and trace kernels work on.

#import "shared/intersect.wgsl"

// `reference::shadow::SHADOW_T_MAX`: rays stop 2^-16 of the way short of the light.
const SHADOW_T_MAX: f32 = 0.9999847412109375;
const LIGHT_SPOT: u32 = 1u;

struct ShadowParams {
    light_position: vec3<f32>,
    light_kind: u32,
    light_direction: vec3<f32>,
    light_range: f32,
    cos_outer: f32,
    light_index: u32,
    // The light's bit in its word of the shadow mask, and where that word's plane starts
    // (word * pixels).
    mask_bit: u32,
    mask_offset: u32,
    light_grid_width: u32,
    light_grid_height: u32,
    // Fixed-point scale of the summed ray directions (pixels * scale < 2^30).
    direction_scale: f32,
    // Always 0; see `shared/exact_math.wgsl`.
    contraction_guard: u32,
}

fn surface_point(v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>, u: f32, v: f32) -> vec3<f32> {
    return v0 + mul3(v1 - v0, u) + mul3(v2 - v0, v);
}

fn unit_normal(v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>) -> vec3<f32> {
    let n = cross3(v1 - v0, v2 - v0);
    return n / sqrt(dot3(n, n));
}

fn offset_axis(p: f32, n: f32) -> f32 {
    if abs(p) < 1.0 / 32.0 {
        return p + mul(1.0 / 65536.0, n);
    }
    let steps = i32(256.0 * n);
    return bitcast<f32>(bitcast<i32>(p) + select(steps, -steps, p < 0.0));
}

fn offset_ray_origin(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return vec3<f32>(offset_axis(p.x, n.x), offset_axis(p.y, n.y), offset_axis(p.z, n.z));
}

// `light_reaches`: the light is on the facing side, within range and inside a spot's cone.
fn light_reaches(
    position: vec3<f32>,
    kind: u32,
    direction: vec3<f32>,
    range: f32,
    cos_outer: f32,
    point: vec3<f32>,
    facing: vec3<f32>,
) -> bool {
    let offset = position - point;
    let distance = sqrt(dot3(offset, offset));
    if !(distance > 0.0) {
        return false;
    }
    let to_light = offset / distance;
    if !(dot3(facing, to_light) > 0.0) {
        return false;
    }
    // `&`, not `&&`: see `tests/common/uniform_branches.rs`.
    let out_of_range = (range > 0.0) & !(distance < range);
    let outside_cone = (kind == LIGHT_SPOT) & !(-dot3(direction, to_light) > cos_outer);
    return !(out_of_range | outside_cone);
}

// Whether `ray` (from the shadowed point, direction `to_light`) hits the triangle for
// 0 < t < SHADOW_T_MAX; single-sided triangles only on their side facing the light
// (`CullMode::SingleSidedFrontFaces`).
fn shadow_hit(ray: WatertightRay, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, single_sided: bool) -> bool {
    let culled = select(CULL_NEITHER, CULL_FRONT, single_sided);
    return intersect_triangle_culled(ray, p0, p1, p2, 0.0, SHADOW_T_MAX, culled).w != 0.0;
}
