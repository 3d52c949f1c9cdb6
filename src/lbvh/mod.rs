//! A GPU LBVH, the BVH baseline the grids are compared with: built every frame from the
//! triangle-setup buffers and traversed for closest or any hit over a ray buffer.
//!
//! Build ([`LbvhBuild::record`]), one compute pass, no CPU readback:
//!
//! 1. `lbvh_morton.wgsl`: the triangle count against the capacity, the bounds of the valid
//!    triangles' centroids, a 30-bit Morton code per triangle in those bounds (invalid
//!    triangles get a code above all others and are never entered: their boxes are empty);
//! 2. [`RadixSort`](crate::primitives::RadixSort) of (code, triangle id) on 31 bits, stable, so
//!    equal codes keep id order;
//! 3. `lbvh_tree.wgsl`: the binary radix tree of Karras (*Maximizing Parallelism in the
//!    Construction of BVHs, Octrees, and k-d Trees*, HPG 2012), duplicate codes told apart by
//!    their sorted index;
//! 4. `lbvh_bounds.wgsl`: bounds bottom-up with one arrival counter per node (the second child
//!    to arrive computes the parent; nobody waits).
//!
//! Height: with the index tie-break every key (31-bit code, 32-bit index) is distinct and
//! the tree is their binary radix tree, whose common prefixes grow by at least one bit per
//! level: at most [`MAX_TREE_HEIGHT`] levels whatever the codes (all equal included), which
//! bounds a leaf's climb and the traversal stack.
//!
//! Traversal ([`LbvhTracer`], `lbvh_traverse.wgsl`): a stack per ray, nearer child first,
//! the watertight test and the shared hit rule, so results are those of
//! [`reference::Bvh`](crate::reference::Bvh) (same triangle, or a tie). One invocation visits
//! at most [`STEPS_PER_ROUND`] nodes; a ray that needs more continues in the next round (see
//! [`traverse`]). [`cpu`] mirrors the build.

pub mod build;
pub mod cpu;
pub mod traverse;

pub use build::{LbvhBuild, LbvhParams, LbvhStage};
pub use traverse::{LbvhTracer, TraceParams, STEPS_PER_ROUND};

crate::gpu_struct! {
    /// One node (`shaders/shared/lbvh.wgsl`): internal nodes `0..n-1`, then leaf `i` (the
    /// `i`-th triangle in Morton order) at `n - 1 + i`; the root is node 0.
    pub struct LbvhNode {
        pub bounds_min: [f32; 3],
        /// Internal node: left child. Leaf: the triangle id.
        pub left: u32,
        pub bounds_max: [f32; 3],
        /// Internal node: right child. Leaf: [`LEAF`].
        pub right: u32,
    }
}

/// [`LbvhNode::right`] of a leaf.
pub const LEAF: u32 = u32::MAX;
/// The parent of the root.
pub const NO_PARENT: u32 = u32::MAX;
/// Morton code of a triangle that is not valid (`LBVH_INVALID_CODE`): above every 30-bit code.
pub const INVALID_CODE: u32 = 1 << 30;
/// Key bits the sort orders on: 30 code bits and the invalid bit.
pub const KEY_BITS: u32 = 31;
/// Most levels of internal nodes above a leaf (`LBVH_MAX_HEIGHT`): the common prefix of two
/// distinct (code, index) keys is 1..=63 bits long.
pub const MAX_TREE_HEIGHT: u32 = 64;

impl LbvhNode {
    /// Whether the node is a leaf.
    pub fn is_leaf(&self) -> bool {
        self.right == LEAF
    }
}
