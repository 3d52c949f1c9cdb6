// What the uniform-grid tracers (IVW and EC) share: the ray record, clipping to the grid,
// cell exits for the 3D-DDA and the one ray-triangle call. Importers declare
// `triangle_vertices`, `triangle_vertices_high` and `triangle_flags`.

#import "shared/ray.wgsl"
#import "shared/uniform_grid.wgsl"
#import "shared/triangle_corners.wgsl"

// The ray's interval inside the grid box, [t_enter, t_exit] within (t_min, t_max); empty
// (x > y or NaN) when it misses the box. Axes the ray is parallel to only test the origin.
fn clip_to_grid(grid: UniformGridInfo, ray: Ray) -> vec2<f32> {
    let lo = grid.origin;
    let hi = cell_min_corner(grid, grid.dims);
    var t0 = ray.t_min;
    var t1 = ray.t_max;
    for (var k = 0u; k < 3u; k++) {
        let d = ray.direction[k];
        let o = ray.origin[k];
        if d == 0.0 {
            if o < lo[k] || o > hi[k] {
                return vec2<f32>(1.0, 0.0);
            }
        } else {
            let a = (lo[k] - o) / d;
            let b = (hi[k] - o) / d;
            t0 = max(t0, min(a, b));
            t1 = min(t1, max(a, b));
        }
    }
    return vec2<f32>(t0, t1);
}

// Where the ray leaves cell coordinate `cell` along each axis (+inf on axes it is parallel to).
fn cell_exits(grid: UniformGridInfo, ray: Ray, cell: vec3<u32>) -> vec3<f32> {
    return vec3<f32>(cell_exit(grid, ray, cell, 0u), cell_exit(grid, ray, cell, 1u), cell_exit(grid, ray, cell, 2u));
}

// `cell_exits` along axis `k` alone: a step along one axis leaves the other exits as they
// were, so walks recompute only the axis they stepped along (the same bits).
fn cell_exit(grid: UniformGridInfo, ray: Ray, cell: vec3<u32>, k: u32) -> f32 {
    let d = ray.direction[k];
    if d == 0.0 {
        return f32_infinity();
    }
    let plane = cell[k] + select(0u, 1u, d > 0.0);
    let p = grid.origin[k] + mul(f32(plane), grid.cell_size[k]);
    return (p - ray.origin[k]) / d;
}

// The ray test of the uniform-grid tracers (watertight; `wray` is
// `watertight_ray(ray.origin, ray.direction)`); invalid triangles never hit (their corners
// are zero), single-sided ones ignore their `culled` face (CULL_*: back faces for rays from
// the camera, front faces for shadow rays towards a light).
fn test_triangle(triangle: u32, wray: WatertightRay, ray: Ray, culled: u32) -> vec4<f32> {
    let face = select(culled, CULL_NEITHER, (triangle_flags[triangle] & TRIANGLE_DOUBLE_SIDED) != 0u);
    return intersect_triangle_culled(wray, triangle_corner(triangle, 0u).xyz, triangle_corner(triangle, 1u).xyz, triangle_corner(triangle, 2u).xyz, ray.t_min, ray.t_max, face);
}
