// The fastest word copy found on lavapipe, the bandwidth ceiling the primitives bench divides
// by ("% of kernel copy"): 1024-invocation workgroups (the bench sets WORKGROUP_SIZE to 1024
// where the adapter allows it; WebGPU guarantees 256), each invocation copying QUADS vec4,
// striped so that neighbouring invocations touch neighbouring vec4. Copies the first
// len[0] / 4 vec4; no barrier.
// Tried (4M words, same run): vec4 per invocation in consecutive runs instead of striped,
// 64/256-invocation workgroups, 1/2/8/16 vec4 per invocation and u32 stores after vec4 loads
// were 5-60% slower; u32 loads and stores 3-6x slower.

override QUADS: u32 = 4u;
override WORKGROUP_SIZE: u32 = 256u;

@group(0) @binding(0) var<storage, read> len: array<u32>;
@group(0) @binding(1) var<storage, read> quads_in: array<vec4<u32>>;
@group(0) @binding(2) var<storage, read_write> quads_out: array<vec4<u32>>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn copy_quads(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let quads = len[0] / 4u;
    for (var k = 0u; k < QUADS; k++) {
        let i = (wid.x * QUADS + k) * WORKGROUP_SIZE + lid;
        if i < quads {
            quads_out[i] = quads_in[i];
        }
    }
}
