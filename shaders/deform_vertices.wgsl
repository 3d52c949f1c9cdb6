// Per-frame world-space vertices: morph targets, then linear blend over up to four palette
// transforms (node matrices for rigid meshes, joint matrices for skins). One invocation per
// vertex. CPU mirror: `scene::deform::deform_vertex`.

#import "shared/dispatch.wgsl"
#import "shared/exact_math.wgsl"
#import "shared/rest_vertices.wgsl"
#import "shared/scene_types.wgsl"

struct DeformParams {
    vertex_count: u32,
    palette_len: u32,
    morph_delta_count: u32,
    morph_weight_count: u32,
}

@group(0) @binding(0) var<uniform> params: DeformParams;
@group(0) @binding(1) var<storage, read> rest_vertices: array<DeformVertex>;
@group(0) @binding(7) var<storage, read> rest_vertices_high: array<DeformVertex>;
@group(0) @binding(2) var<storage, read> morph_deltas: array<MorphDelta>;
@group(0) @binding(3) var<storage, read> morph_weights: array<f32>;
@group(0) @binding(4) var<storage, read> palette: array<mat4x4<f32>>;
@group(0) @binding(5) var<storage, read_write> positions_out: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> normals_out: array<vec4<f32>>;

@compute @workgroup_size(256)
fn deform(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = linear_workgroup_id(wid, nwg) * 256u + lid;
    if i >= params.vertex_count {
        return;
    }
    let vertex = rest_vertex(i);
    var position = vertex.position;
    var normal = vertex.normal;
    for (var morph = 0u; morph < vertex.morph_count; morph++) {
        let delta_index = vertex.morph_base + morph;
        let weight_index = vertex.weight_base + morph;
        // Out-of-range indices are skipped, as on the CPU: bad input never faults.
        if delta_index < params.morph_delta_count && weight_index < params.morph_weight_count {
            let weight = morph_weights[weight_index];
            position += weight * morph_deltas[delta_index].position;
            normal += weight * morph_deltas[delta_index].normal;
        }
    }
    var world_position = vec3<f32>(0.0);
    var world_normal = vec3<f32>(0.0);
    for (var k = 0u; k < 4u; k++) {
        let weight = vertex.weights[k];
        let joint = vertex.joints[k];
        if weight == 0.0 || joint >= params.palette_len {
            continue;
        }
        let m = palette[joint];
        world_position += weight * (m * vec4<f32>(position, 1.0)).xyz;
        // Inverse-transpose of the linear part by cofactors; a collapsed joint adds nothing.
        let a0 = m[0].xyz;
        let a1 = m[1].xyz;
        let a2 = m[2].xyz;
        let c0 = cross3(a1, a2);
        let det = dot3(a0, c0);
        if abs(det) >= 1e-20 {
            let normal_matrix = mat3x3<f32>(c0, cross3(a2, a0), cross3(a0, a1)) * (1.0 / det);
            world_normal += weight * (normal_matrix * normal);
        }
    }
    let length_squared = dot(world_normal, world_normal);
    if length_squared > 0.0 {
        world_normal = world_normal * inverseSqrt(length_squared);
    }
    positions_out[i] = vec4<f32>(world_position, 1.0);
    normals_out[i] = vec4<f32>(world_normal, 0.0);
}
