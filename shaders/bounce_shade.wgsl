// Shading of one bounce's hits and their deterministic accumulation into the pixels.
// `shade_rays`: each ray's weighted radiance, its hit lit by `shared/surface.wgsl` as the
// primary shading lights it, a light counting where it reaches the point and its shadow ray
// (`bounce_shadow_rays.wgsl`) found nothing. `accumulate`: a pixel's rays are contiguous in
// the list (spawned in parent order), so the first ray of each run sums the run in list order
// and adds it to the pixel's radiance, with no atomics; the first bounce also writes the
// bounce1 AOV from the pixel's first ray. `resolve_image` tonemaps the radiance after the
// last bounce.

#import "shared/bounce.wgsl"

@group(0) @binding(0) var<uniform> params: ShadeParams;
@group(0) @binding(1) var<uniform> bounce: BounceParams;
@group(0) @binding(2) var<storage, read> triangles: array<Triangle>;
// Texture coordinates, one per vertex.
@group(0) @binding(3) var<storage, read> uvs: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read> normals: array<vec4<f32>>;
// World positions, one per vertex: the corners of the triangles `surface_at` meets.
@group(0) @binding(5) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> materials: array<GpuMaterial>;
@group(0) @binding(7) var<storage, read> textures: array<TextureInfo>;
@group(0) @binding(8) var<storage, read> texels: array<u32>;
@group(0) @binding(9) var<storage, read> lights: array<GpuLight>;
@group(0) @binding(10) var<storage, read> rays: array<Ray>;
@group(0) @binding(11) var<storage, read> paths: array<PathInfo>;
@group(0) @binding(12) var<storage, read> hits: array<RayHitWords>;
@group(0) @binding(13) var<storage, read> ray_count: array<u32, 4>;
@group(0) @binding(14) var<storage, read> shadow_hits: array<RayHitWords>;
@group(0) @binding(15) var<storage, read_write> ray_radiance: array<vec4<f32>>;
@group(0) @binding(16) var<storage, read_write> radiance_out: array<vec4<f32>>;
@group(0) @binding(17) var<storage, read_write> rgba8_out: array<u32>;
@group(0) @binding(18) var<storage, read_write> bounce1_out: array<vec2<u32>>;

fn element(wid: vec3<u32>, nwg: vec3<u32>, lid: u32) -> u32 {
    return linear_workgroup_id(wid, nwg) * BOUNCE_GROUP_SIZE + lid;
}

@compute @workgroup_size(BOUNCE_GROUP_SIZE)
fn shade_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = bounce.contraction_guard;
    let i = element(wid, nwg, lid);
    if i >= ray_count[0] {
        return;
    }
    let s = surface_at(ray_hit_from_words(hits[i]), unit3(rays[i].direction));
    var irradiance = vec3<f32>(0.0);
    if s.hit {
        // Bounded by the buffer too (`tests/common/uniform_branches.rs`).
        for (var l = 0u; l < min(bounce.light_count, arrayLength(&lights)); l++) {
            let light = lights[l];
            if light_reaches_surface(s, light) && ray_hit_from_words(shadow_hits[i * bounce.light_count + l]).triangle == NO_TRIANGLE {
                irradiance += direct_light(s, light);
            }
        }
    }
    let spawns = bounce.depth < params.bounces;
    ray_radiance[i] = vec4<f32>(local_radiance(s, irradiance, spawns) * paths[i].weight, 0.0);
}

@compute @workgroup_size(BOUNCE_GROUP_SIZE)
fn accumulate(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = element(wid, nwg, lid);
    let count = ray_count[0];
    if i >= count {
        return;
    }
    let pixel = paths[i].pixel;
    if i > 0u && paths[i - 1u].pixel == pixel {
        return;
    }
    // A pixel has at most 2^depth rays at bounce `depth` (two children a hit).
    let end = min(count, i + (1u << bounce.depth));
    var sum = vec3<f32>(0.0);
    for (var j = i; j < end; j++) {
        if paths[j].pixel != pixel {
            break;
        }
        sum += ray_radiance[j].xyz;
    }
    radiance_out[pixel] += vec4<f32>(sum, 0.0);
    if bounce.depth == 1u {
        let hit = ray_hit_from_words(hits[i]);
        bounce1_out[pixel] = vec2<u32>(hit.triangle, bitcast<u32>(hit.t));
    }
}

@compute @workgroup_size(BOUNCE_GROUP_SIZE)
fn resolve_image(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let p = element(wid, nwg, lid);
    if p >= bounce.pixel_count {
        return;
    }
    rgba8_out[p] = encode_pixel(radiance_out[p].xyz);
}
