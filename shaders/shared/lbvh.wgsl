// The LBVH's node layout and build parameters, shared by its build and traversal stages
// (`lbvh::LbvhNode`, `lbvh::LbvhParams`).
//
// A tree over n leaves has 2n - 1 nodes: internal nodes 0..n-1 (Karras's numbering, root 0),
// then leaf i (the i-th triangle in Morton order) at node n - 1 + i. With one triangle the
// leaf is the root.

struct LbvhNode {
    bounds_min: vec3<f32>,
    // Internal node: left child. Leaf: triangle id.
    left: u32,
    bounds_max: vec3<f32>,
    // Internal node: right child. Leaf: LBVH_LEAF.
    right: u32,
}

struct LbvhParams {
    triangle_capacity: u32,
    // 0; see `shared/exact_math.wgsl`.
    contraction_guard: u32,
    _pad0: u32,
    _pad1: u32,
}

const LBVH_LEAF: u32 = 0xffffffffu;
const LBVH_NO_PARENT: u32 = 0xffffffffu;
// Morton code of a triangle that is not valid: above every 30-bit code, so invalid triangles
// sort last and gather in subtrees whose bounds stay empty.
const LBVH_INVALID_CODE: u32 = 0x40000000u;
// Most internal levels above a leaf: every code has bit 31 clear, so the common prefix of two
// keys (code, then sorted index as tie-break: 63 bits) is 1..=63 bits long and grows by at
// least one per level down the tree. A leaf's climb and a traversal stack never need more.
const LBVH_MAX_HEIGHT: u32 = 64u;
// Invocations of the per-triangle build kernels.
const LBVH_GROUP_SIZE: u32 = 256u;
