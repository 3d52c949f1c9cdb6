//! Plain-Rust mirror of the LBVH build, stage for stage: the same codes (bit for bit where
//! f32 division is correctly rounded, as on lavapipe), the same topology from the same
//! codes, the same bounds.

use glam::Vec3;

use super::{LbvhNode, INVALID_CODE, LEAF, MAX_TREE_HEIGHT, NO_PARENT};
use crate::frame_setup::cpu::{f32_to_key, key_to_f32};
use crate::reference::TriangleSet;

/// A built tree, as the GPU leaves it.
#[derive(Clone, Debug, PartialEq)]
pub struct CpuLbvh {
    /// The Morton codes in sorted order.
    pub keys: Vec<u32>,
    /// The triangle ids in that order (ties by id).
    pub triangles: Vec<u32>,
    /// `2n - 1` nodes (see [`LbvhNode`]).
    pub nodes: Vec<LbvhNode>,
    /// Each node's parent ([`NO_PARENT`] for the root).
    pub parents: Vec<u32>,
}

/// The centre of a triangle's box, as `centroid` in `lbvh_morton.wgsl`.
fn centroid([p0, p1, p2]: [Vec3; 3]) -> Vec3 {
    (p0.min(p1).min(p2) + p0.max(p1).max(p2)) * 0.5
}

/// The bounds of the valid triangles' centroids, through the shader's ordered keys (so a
/// `-0.0` reads back as the GPU's atomics leave it).
pub fn centroid_bounds(set: &TriangleSet) -> (Vec3, Vec3) {
    let mut lo = [f32_to_key(f32::INFINITY); 3];
    let mut hi = [f32_to_key(f32::NEG_INFINITY); 3];
    for (id, corners) in set.tested_corners().enumerate() {
        if !set.is_hittable(id as u32) {
            continue;
        }
        let c = centroid(corners);
        for axis in 0..3 {
            lo[axis] = lo[axis].min(f32_to_key(c[axis]));
            hi[axis] = hi[axis].max(f32_to_key(c[axis]));
        }
    }
    let decode = |k: [u32; 3]| Vec3::new(key_to_f32(k[0]), key_to_f32(k[1]), key_to_f32(k[2]));
    (decode(lo), decode(hi))
}

/// 10 bits spread to every third bit of 30.
fn spread_bits(x: u32) -> u32 {
    let mut v = x & 0x3ff;
    v = (v | (v << 16)) & 0x0300_00ff;
    v = (v | (v << 8)) & 0x0300_f00f;
    v = (v | (v << 4)) & 0x030c_30c3;
    v = (v | (v << 2)) & 0x0924_9249;
    v
}

/// The cell (0..=1023) of `x` on one axis; 0 for NaN.
fn quantize(x: f32) -> u32 {
    if x > 0.0 {
        x.min(1023.0) as u32
    } else {
        0
    }
}

/// Per triangle id, its 30-bit Morton code in the centroid bounds ([`INVALID_CODE`] for a
/// triangle that is not valid), as `morton_codes` in `lbvh_morton.wgsl`.
pub fn morton_codes(set: &TriangleSet) -> Vec<u32> {
    let (lo, hi) = centroid_bounds(set);
    let extent = hi - lo;
    let scale = Vec3::select(extent.cmpgt(Vec3::ZERO), 1024.0 / extent, Vec3::ZERO);
    set.tested_corners()
        .enumerate()
        .map(|(id, corners)| {
            if !set.is_hittable(id as u32) {
                return INVALID_CODE;
            }
            let x = (centroid(corners) - lo) * scale;
            (spread_bits(quantize(x.x)) << 2)
                | (spread_bits(quantize(x.y)) << 1)
                | spread_bits(quantize(x.z))
        })
        .collect()
}

/// The tree the GPU builds from `codes` (one per triangle id): stable sort, Karras tree,
/// bounds.
pub fn build_from_codes(set: &TriangleSet, codes: &[u32]) -> CpuLbvh {
    let mut order: Vec<u32> = (0..codes.len() as u32).collect();
    order.sort_by_key(|&id| codes[id as usize]);
    let keys: Vec<u32> = order.iter().map(|&id| codes[id as usize]).collect();
    let (mut nodes, parents) = build_tree(&keys, &order);
    fit_bounds(set, &mut nodes, &parents);
    CpuLbvh {
        keys,
        triangles: order,
        nodes,
        parents,
    }
}

/// The tree of `set`, codes included.
pub fn build(set: &TriangleSet) -> CpuLbvh {
    build_from_codes(set, &morton_codes(set))
}

/// Common prefix length of sorted keys `i` and `j` (index as tie-break), -1 outside 0..n.
fn common_prefix(keys: &[u32], i: i64, j: i64) -> i64 {
    if j < 0 || j >= keys.len() as i64 {
        return -1;
    }
    let (ki, kj) = (keys[i as usize], keys[j as usize]);
    if ki == kj {
        return 32 + i64::from(((i as u32) ^ (j as u32)).leading_zeros());
    }
    i64::from((ki ^ kj).leading_zeros())
}

/// Karras's binary radix tree over sorted `keys` (`build_tree` in `lbvh_tree.wgsl`): nodes
/// with children (bounds zero) and parents.
pub fn build_tree(keys: &[u32], triangles: &[u32]) -> (Vec<LbvhNode>, Vec<u32>) {
    let n = keys.len();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let mut nodes = vec![LbvhNode::default(); 2 * n - 1];
    let mut parents = vec![NO_PARENT; 2 * n - 1];
    for (i, &triangle) in triangles.iter().enumerate() {
        nodes[n - 1 + i] = LbvhNode {
            left: triangle,
            right: LEAF,
            ..Default::default()
        };
    }
    let delta = |i: i64, j: i64| common_prefix(keys, i, j);
    let child = |split: i64, end: i64| {
        if split == end {
            (n as i64 - 1 + split) as u32
        } else {
            split as u32
        }
    };
    for i in 0..n as i64 - 1 {
        let d = if delta(i, i + 1) > delta(i, i - 1) {
            1
        } else {
            -1
        };
        let prefix_min = delta(i, i - d);
        let mut length_max = 2;
        while length_max <= n as i64 && delta(i, i + length_max * d) > prefix_min {
            length_max *= 2;
        }
        let mut length = 0;
        let mut step = length_max / 2;
        while step >= 1 {
            if delta(i, i + (length + step) * d) > prefix_min {
                length += step;
            }
            step /= 2;
        }
        let j = i + length * d;
        let prefix_node = delta(i, j);
        let mut split = 0;
        let mut divisor = 2;
        let mut step = (length + divisor - 1) / divisor;
        loop {
            if delta(i, i + (split + step) * d) > prefix_node {
                split += step;
            }
            if step <= 1 {
                break;
            }
            divisor *= 2;
            step = (length + divisor - 1) / divisor;
        }
        let gamma = i + split * d + d.min(0);
        let left = child(gamma, i.min(j));
        let right = child(gamma + 1, i.max(j));
        nodes[i as usize].left = left;
        nodes[i as usize].right = right;
        parents[left as usize] = i as u32;
        parents[right as usize] = i as u32;
    }
    (nodes, parents)
}

/// Bounds bottom-up (`fit_bounds` in `lbvh_bounds.wgsl`): leaf boxes (empty for an invalid
/// triangle), then each internal node the union of its children's.
pub fn fit_bounds(set: &TriangleSet, nodes: &mut [LbvhNode], parents: &[u32]) {
    let n = nodes.len().div_ceil(2);
    let corners: Vec<[Vec3; 3]> = set.tested_corners().collect();
    let mut arrivals = vec![0u32; n.saturating_sub(1)];
    for i in 0..n {
        let mut node = n - 1 + i;
        let triangle = nodes[node].left;
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        if set.is_hittable(triangle) {
            let [p0, p1, p2] = corners[triangle as usize];
            lo = p0.min(p1).min(p2);
            hi = p0.max(p1).max(p2);
        }
        nodes[node].bounds_min = lo.to_array();
        nodes[node].bounds_max = hi.to_array();
        for _ in 0..MAX_TREE_HEIGHT {
            let parent = parents[node];
            if parent == NO_PARENT {
                break;
            }
            arrivals[parent as usize] += 1;
            if arrivals[parent as usize] == 1 {
                break;
            }
            let p = nodes[parent as usize];
            let sibling = if p.left == node as u32 {
                p.right
            } else {
                p.left
            };
            let s = nodes[sibling as usize];
            lo = lo.min(Vec3::from_array(s.bounds_min));
            hi = hi.max(Vec3::from_array(s.bounds_max));
            nodes[parent as usize].bounds_min = lo.to_array();
            nodes[parent as usize].bounds_max = hi.to_array();
            node = parent as usize;
        }
    }
}

/// Levels of the tree: 0 for none, 1 for a single leaf.
pub fn height(tree: &CpuLbvh) -> u32 {
    if tree.nodes.is_empty() {
        return 0;
    }
    let mut best = 0;
    let mut stack = vec![(0u32, 1u32)];
    while let Some((node, depth)) = stack.pop() {
        best = best.max(depth);
        let n = tree.nodes[node as usize];
        if !n.is_leaf() {
            stack.push((n.left, depth + 1));
            stack.push((n.right, depth + 1));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree_of(keys: &[u32]) -> CpuLbvh {
        let triangles: Vec<u32> = (0..keys.len() as u32).collect();
        let (nodes, parents) = build_tree(keys, &triangles);
        CpuLbvh {
            keys: keys.to_vec(),
            triangles,
            nodes,
            parents,
        }
    }

    /// Every node but the root has the parent whose child it is, and every leaf is reached
    /// once from the root.
    fn assert_well_formed(tree: &CpuLbvh) {
        let n = tree.keys.len();
        let mut reached = vec![0; 2 * n - 1];
        let mut stack = vec![0u32];
        while let Some(node) = stack.pop() {
            reached[node as usize] += 1;
            let node_data = tree.nodes[node as usize];
            if !node_data.is_leaf() {
                for child in [node_data.left, node_data.right] {
                    assert_eq!(tree.parents[child as usize], node);
                    stack.push(child);
                }
            }
        }
        assert!(reached.iter().all(|&r| r == 1), "every node once");
        assert_eq!(tree.parents[0], NO_PARENT);
    }

    #[test]
    fn equal_codes_split_by_index_into_a_balanced_tree() {
        for n in [1usize, 2, 3, 1000, 4096] {
            let tree = tree_of(&vec![7; n]);
            assert_well_formed(&tree);
            let balanced = usize::BITS - (n - 1).leading_zeros() + 1;
            assert_eq!(height(&tree), balanced, "{n} equal codes");
        }
    }

    #[test]
    fn the_deepest_trees_stay_within_the_height_bound() {
        // One run of equal codes under each of 30 nested prefixes: a chain of 30 code levels,
        // each ending in an index-split subtree.
        let mut keys: Vec<u32> = (0..30)
            .flat_map(|bit| std::iter::repeat_n(1u32 << bit, 1 << (bit % 8)))
            .chain(std::iter::once(0))
            .collect();
        keys.push(INVALID_CODE);
        keys.sort_unstable();
        let tree = tree_of(&keys);
        assert_well_formed(&tree);
        assert!(height(&tree) >= 30, "a deep tree: {}", height(&tree));
        assert!(height(&tree) <= MAX_TREE_HEIGHT);
    }
}
