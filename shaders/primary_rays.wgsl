// Primary rays for the object-space accelerators (`--accel uniform|bvh`,
// `render::accel::primary_rays`). `generate_primary_rays` writes each pixel's ray as a batch
// ray: the one the camera grid traces (`pixel_ray` from the eye, t_min = near_clip /
// depth_per_unit_t, no far limit), so that the tracers' hits agree with the grid's.
// `store_primary_hits` copies a tracer's own hits into the frame's hits buffer, which shading
// and the shadow passes read.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"
#import "shared/ray.wgsl"

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> config: GridConfig;
@group(0) @binding(2) var<storage, read_write> rays: array<Ray>;
@group(0) @binding(3) var<storage, read> traced_hits: array<RayHitWords>;
@group(0) @binding(4) var<storage, read_write> hits: array<RayHitWords>;

@compute @workgroup_size(GROUP_SIZE)
fn generate_primary_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = config.contraction_guard;
    let pixel = global_index(lid, wid, nwg);
    if pixel >= camera.width * camera.height {
        return;
    }
    let dir = pixel_ray(camera, pixel % camera.width, pixel / camera.width);
    let t_min = config.near_clip / depth_per_unit_t(camera, dir);
    rays[pixel] = Ray(camera.eye, t_min, dir, f32_infinity());
}

@compute @workgroup_size(GROUP_SIZE)
fn store_primary_hits(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let pixel = global_index(lid, wid, nwg);
    if pixel >= camera.width * camera.height {
        return;
    }
    hits[pixel] = traced_hits[pixel];
}
