// The shadow rays of one bounce's hits, one per (ray, light) at index ray * lights + light:
// for a light that reaches the hit (`light_reaches`, as the primary shadows decide it), a ray
// from the light to the hit's offset origin (`offset_ray_origin`), `light + t (origin -
// light)` for 2^-16 < t < 1, which is the primary shadow ray's interval run backwards; traced
// any-hit with single-sided triangles culled from behind, it is occluded exactly by what
// occludes the primary shadow ray (single-sided triangles only from their light-facing
// side); the others get an empty ray. Their count, rays * lights, is the trace's.
// `note_walks_left` keeps the most rays a trace left walking, for the renderer's redo.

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
@group(0) @binding(11) var<storage, read> hits: array<RayHitWords>;
@group(0) @binding(12) var<storage, read> ray_count: array<u32, 4>;
@group(0) @binding(13) var<storage, read_write> shadow_rays: array<Ray>;
@group(0) @binding(14) var<storage, read> walks_left: array<u32>;
@group(0) @binding(15) var<storage, read_write> stats: array<atomic<u32>>;
// rays * lights: the shadow rays' count for the tracer.
@group(0) @binding(16) var<storage, read_write> shadow_count: array<u32>;

// 1 - SHADOW_T_MAX: the primary shadow ray stops this fraction short of the light.
const SHADOW_T_LIGHT: f32 = 1.52587890625e-5;

@compute @workgroup_size(BOUNCE_GROUP_SIZE)
fn spawn_shadow_rays(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = bounce.contraction_guard;
    let i = linear_workgroup_id(wid, nwg) * BOUNCE_GROUP_SIZE + lid;
    let count = ray_count[0];
    if i >= count {
        return;
    }
    let s = surface_shape_at(ray_hit_from_words(hits[i]), unit3(rays[i].direction));
    let origin = offset_ray_origin(s.point, s.facing);
    // Bounded by the buffer too (`tests/common/uniform_branches.rs`).
    for (var l = 0u; l < min(bounce.light_count, arrayLength(&lights)); l++) {
        var ray = empty_ray();
        if s.hit && light_reaches_surface(s, lights[l]) {
            let light = lights[l].position;
            ray = Ray(light, SHADOW_T_LIGHT, origin - light, 1.0);
        }
        shadow_rays[i * bounce.light_count + l] = ray;
    }
}

// The shadow rays' count, in a dispatch of its own: over an empty list the dispatch above
// runs no workgroup, and the count would stay an earlier frame's.
@compute @workgroup_size(1)
fn count_shadow_rays() {
    shadow_count[0] = ray_count[0] * bounce.light_count;
}

@compute @workgroup_size(1)
fn note_walks_left() {
    atomicMax(&stats[STAT_WALKS_LEFT], walks_left[0]);
}
