//! A plain-Rust bounding volume hierarchy: binned SAH build, iterative traversal.
//!
//! It answers exactly what [`super::brute_force`] answers (same intersection
//! code, same hit rule); it only skips triangles whose boxes the ray cannot
//! reach. The box test is widened slightly so that rounding in the slab test
//! does not skip a triangle the triangle test accepts.

use super::{CullMode, RayHit, TriangleSet, WatertightRay};
use glam::Vec3;

/// SAH bins per axis.
pub const BIN_COUNT: usize = 16;
/// Most triangles a leaf may hold.
pub const MAX_LEAF_SIZE: usize = 4;
/// Relative widening of the ray's box interval. The slab test's `t` and the
/// triangle test's `t` round differently: without it, a ray through a shared
/// edge of a flat (zero-thickness box) mesh can prune the neighbour that wins
/// the tie by id, and grazing rays, whose triangle `t` is poorly conditioned,
/// can be pruned too.
const BOX_INTERVAL_SLACK: f32 = 1e-4;

#[derive(Clone, Copy, Debug)]
struct Aabb {
    min: Vec3,
    max: Vec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    fn grow_point(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    fn grow(&mut self, other: &Aabb) {
        self.min = self.min.min(other.min);
        self.max = self.max.max(other.max);
    }

    /// Half the surface area (the SAH only compares areas).
    fn half_area(&self) -> f32 {
        let e = self.max - self.min;
        if e.x < 0.0 {
            return 0.0;
        }
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    /// Entry `t` of the ray into the box (interval widened for rounding and
    /// clipped to `[t_min, t_max]`); `None` if the ray misses the box in that range.
    fn ray_interval(&self, o: Vec3, inv_d: Vec3, t_min: f32, t_max: f32) -> Option<f32> {
        let t0 = (self.min - o) * inv_d;
        let t1 = (self.max - o) * inv_d;
        let (mut near, mut far) = (f32::NEG_INFINITY, f32::INFINITY);
        for axis in 0..3 {
            let (a, b) = (t0[axis], t1[axis]);
            // NaN is 0 * inf: a ray parallel to this axis' slabs with its origin
            // on one of them lies in the closed box's face, so the axis does not
            // bound it.
            if a.is_nan() || b.is_nan() {
                continue;
            }
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
        // Infinite ends (unbounded axes) stay infinite; the slack scales with the finite ones.
        let finite_abs = |t: f32| if t.is_finite() { t.abs() } else { 0.0 };
        let slack = BOX_INTERVAL_SLACK * finite_abs(near).max(finite_abs(far));
        let (near, far) = (near - slack, far + slack);
        let enter = near.max(t_min);
        let exit = far.min(t_max);
        (enter <= exit).then_some(enter)
    }
}

/// One node; `count > 0` marks a leaf over `ids[first..first + count]`,
/// otherwise the children are nodes `first` and `first + 1`.
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    first: u32,
    count: u32,
}

/// A BVH over a [`TriangleSet`]'s hittable triangles.
#[derive(Debug)]
pub struct Bvh<'a> {
    triangles: &'a TriangleSet,
    nodes: Vec<Node>,
    ids: Vec<u32>,
}

impl<'a> Bvh<'a> {
    /// Builds the hierarchy with binned SAH ([`BIN_COUNT`] bins, leaves of at
    /// most [`MAX_LEAF_SIZE`] triangles). Never-hit triangles (non-finite or
    /// zero-area) are left out. When all centroids in a node coincide the
    /// node is split in half by index, so leaves stay small even for
    /// thousands of identical triangles.
    pub fn build(triangles: &'a TriangleSet) -> Bvh<'a> {
        let mut ids: Vec<u32> = (0..triangles.len() as u32)
            .filter(|&id| triangles.is_hittable(id))
            .collect();
        let bounds: Vec<Aabb> = triangles
            .vertices()
            .iter()
            .map(|tri| {
                let mut b = Aabb::EMPTY;
                tri.iter().for_each(|&p| b.grow_point(p));
                b
            })
            .collect();
        let centroids: Vec<Vec3> = bounds.iter().map(|b| (b.min + b.max) * 0.5).collect();

        let mut nodes = Vec::new();
        if !ids.is_empty() {
            nodes.push(Node {
                bounds: Aabb::EMPTY,
                first: 0,
                count: ids.len() as u32,
            });
        }
        // Nodes waiting to be bounded and maybe split; explicit stack so a
        // degenerate (deep) tree cannot overflow the call stack.
        let mut pending = if ids.is_empty() { vec![] } else { vec![0usize] };
        while let Some(index) = pending.pop() {
            let first = nodes[index].first as usize;
            let count = nodes[index].count as usize;
            let members = &mut ids[first..first + count];
            let mut node_bounds = Aabb::EMPTY;
            let mut centroid_bounds = Aabb::EMPTY;
            for &id in members.iter() {
                node_bounds.grow(&bounds[id as usize]);
                centroid_bounds.grow_point(centroids[id as usize]);
            }
            nodes[index].bounds = node_bounds;
            if count <= MAX_LEAF_SIZE {
                continue;
            }
            let left_count =
                partition_sah(members, &bounds, &centroids, &centroid_bounds).unwrap_or(count / 2);
            let left = nodes.len();
            nodes.push(Node {
                bounds: Aabb::EMPTY,
                first: first as u32,
                count: left_count as u32,
            });
            nodes.push(Node {
                bounds: Aabb::EMPTY,
                first: (first + left_count) as u32,
                count: (count - left_count) as u32,
            });
            nodes[index] = Node {
                bounds: node_bounds,
                first: left as u32,
                count: 0,
            };
            pending.push(left);
            pending.push(left + 1);
        }
        Bvh {
            triangles,
            nodes,
            ids,
        }
    }

    /// Closest hit of `o + t·d` with `t_min < t < t_max` under `cull` and the hit rule.
    pub fn closest_hit(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32, cull: CullMode) -> RayHit {
        let mut best = RayHit::MISS;
        let ray = WatertightRay::new(o, d);
        self.traverse(o, d, t_min, t_max, |id| {
            if let Some(hit) = self.triangles.intersect_ray(id, &ray, t_min, t_max, cull) {
                best.offer(id, hit);
            }
            // Boxes entered at exactly best.t are still visited (the box test
            // is inclusive): an equal-t hit with a smaller id wins the tie.
            (false, best.t)
        });
        best
    }

    /// Whether anything is hit with `t_min < t < t_max`, from either side.
    pub fn any_hit(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> bool {
        self.any_hit_culled(o, d, t_min, t_max, CullMode::None)
    }

    /// Whether anything is hit with `t_min < t < t_max` under `cull` (shadow rays use
    /// [`CullMode::SingleSidedFrontFaces`]).
    pub fn any_hit_culled(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32, cull: CullMode) -> bool {
        let mut found = false;
        let ray = WatertightRay::new(o, d);
        self.traverse(o, d, t_min, t_max, |id| {
            found = self
                .triangles
                .intersect_ray(id, &ray, t_min, t_max, cull)
                .is_some();
            (found, t_max)
        });
        found
    }

    /// Visits the triangles of leaves the ray may reach, nearer child first.
    /// `visit(id)` tests one triangle and returns (stop, largest `t` still of
    /// interest), which prunes the boxes visited afterwards.
    fn traverse(
        &self,
        o: Vec3,
        d: Vec3,
        t_min: f32,
        t_max: f32,
        mut visit: impl FnMut(u32) -> (bool, f32),
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_d = d.recip();
        let mut box_limit = t_max;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(index) = stack.pop() {
            let node = self.nodes[index as usize];
            // The limit may have shrunk since this node was pushed.
            if node
                .bounds
                .ray_interval(o, inv_d, t_min, box_limit)
                .is_none()
            {
                continue;
            }
            if node.count > 0 {
                for &id in &self.ids[node.first as usize..(node.first + node.count) as usize] {
                    let (stop, limit) = visit(id);
                    if stop {
                        return;
                    }
                    box_limit = box_limit.min(limit);
                }
                continue;
            }
            let (a, b) = (node.first, node.first + 1);
            let enter_a = self.nodes[a as usize]
                .bounds
                .ray_interval(o, inv_d, t_min, box_limit);
            let enter_b = self.nodes[b as usize]
                .bounds
                .ray_interval(o, inv_d, t_min, box_limit);
            match (enter_a, enter_b) {
                (Some(ta), Some(tb)) => {
                    // Push the far child first so the near one pops next.
                    let (near, far) = if ta <= tb { (a, b) } else { (b, a) };
                    stack.push(far);
                    stack.push(near);
                }
                (Some(_), None) => stack.push(a),
                (None, Some(_)) => stack.push(b),
                (None, None) => {}
            }
        }
    }
}

/// Reorders `members` so the SAH-best left side comes first and returns its
/// size, or `None` when no plane separates the centroids (all coincide).
fn partition_sah(
    members: &mut [u32],
    bounds: &[Aabb],
    centroids: &[Vec3],
    centroid_bounds: &Aabb,
) -> Option<usize> {
    let extent = centroid_bounds.max - centroid_bounds.min;
    let bin_of = |axis: usize, id: u32| -> usize {
        let offset = centroids[id as usize][axis] - centroid_bounds.min[axis];
        ((offset * (BIN_COUNT as f32 / extent[axis])) as usize).min(BIN_COUNT - 1)
    };
    // (cost, axis, first right bin)
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        // Centroids are finite (never-hit triangles are left out), so no NaN here.
        if extent[axis] <= 0.0 {
            continue;
        }
        let mut bin_bounds = [Aabb::EMPTY; BIN_COUNT];
        let mut bin_counts = [0usize; BIN_COUNT];
        for &id in members.iter() {
            let bin = bin_of(axis, id);
            bin_bounds[bin].grow(&bounds[id as usize]);
            bin_counts[bin] += 1;
        }
        // Sweep from the right to get the cost of every right side, then from the left.
        let mut right_cost = [0.0f32; BIN_COUNT];
        let mut right_count = [0usize; BIN_COUNT];
        let mut acc = Aabb::EMPTY;
        let mut n = 0;
        for bin in (1..BIN_COUNT).rev() {
            acc.grow(&bin_bounds[bin]);
            n += bin_counts[bin];
            right_cost[bin] = acc.half_area() * n as f32;
            right_count[bin] = n;
        }
        let mut acc = Aabb::EMPTY;
        let mut n = 0;
        for split in 1..BIN_COUNT {
            acc.grow(&bin_bounds[split - 1]);
            n += bin_counts[split - 1];
            if n == 0 || right_count[split] == 0 {
                continue;
            }
            let cost = acc.half_area() * n as f32 + right_cost[split];
            if best.map_or(true, |(c, _, _)| cost < c) {
                best = Some((cost, axis, split));
            }
        }
    }
    let (_, axis, split) = best?;
    // In-place partition: left side = bins below `split`.
    let mut left = 0;
    for i in 0..members.len() {
        if bin_of(axis, members[i]) < split {
            members.swap(i, left);
            left += 1;
        }
    }
    Some(left)
}

#[cfg(test)]
mod tests {
    use super::super::brute_force;
    use super::super::test_support::{random_in_cube, random_ray, random_soup};
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn check_against_brute_force(set: &TriangleSet, rays: &[(Vec3, Vec3)]) {
        let bvh = Bvh::build(set);
        for leaf in bvh.nodes.iter().filter(|n| n.count > 0) {
            assert!(leaf.count as usize <= MAX_LEAF_SIZE);
        }
        for &(o, d) in rays {
            for cull in [CullMode::None, CullMode::SingleSidedBackFaces] {
                let expected = brute_force::closest_hit(set, o, d, 0.0, f32::INFINITY, cull);
                let got = bvh.closest_hit(o, d, 0.0, f32::INFINITY, cull);
                assert_eq!(got, expected, "ray {o} {d} cull {cull:?}");
            }
            let t_max = 2.0;
            assert_eq!(
                bvh.any_hit(o, d, 0.0, t_max),
                brute_force::any_hit(set, o, d, 0.0, t_max),
                "shadow ray {o} {d}"
            );
        }
    }

    #[test]
    fn matches_brute_force_on_random_soups() {
        let mut rng = StdRng::seed_from_u64(0x5eed_b0c5);
        for size in [0usize, 1, 2, 100, 5000] {
            let set = random_soup(&mut rng, size, 0.3);
            let ray_count = if size == 5000 { 300 } else { 1000 };
            let rays: Vec<_> = (0..ray_count).map(|_| random_ray(&mut rng)).collect();
            check_against_brute_force(&set, &rays);
            if size >= 100 {
                let hits = rays
                    .iter()
                    .filter(|(o, d)| {
                        brute_force::closest_hit(&set, *o, *d, 0.0, f32::INFINITY, CullMode::None)
                            .is_hit()
                    })
                    .count();
                assert!(
                    hits > ray_count / 10,
                    "test rays must actually hit ({hits})"
                );
            }
        }
    }

    #[test]
    fn matches_brute_force_on_grazing_rays() {
        // Axis-aligned and near-axis-aligned triangles in the z = 0 plane, rays
        // almost parallel to it: exercises zero-thickness boxes and 0 * inf slabs.
        let mut rng = StdRng::seed_from_u64(7);
        let mut tris = Vec::new();
        for _ in 0..500 {
            let c = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                0.0,
            );
            let mut corner = || {
                c + Vec3::new(
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-1e-3..1e-3) * rng.random_range(0.0f32..1.0).round(),
                )
            };
            tris.push([corner(), corner(), corner()]);
        }
        let flags: Vec<bool> = (0..tris.len()).map(|i| i % 2 == 0).collect();
        let set = TriangleSet::new(&tris, &flags).unwrap();
        let rays: Vec<_> = (0..2000)
            .map(|i| {
                let o = Vec3::new(
                    rng.random_range(-1.5..1.5),
                    rng.random_range(-1.5..1.5),
                    0.0,
                ) + Vec3::Z * [0.0, 1e-4, -1e-4][i % 3];
                let a = rng.random_range(0.0..std::f32::consts::TAU);
                let d = Vec3::new(
                    a.cos(),
                    a.sin(),
                    rng.random_range(-1e-3..1e-3) * (i % 2) as f32,
                );
                (o, d)
            })
            .collect();
        check_against_brute_force(&set, &rays);
    }

    #[test]
    fn matches_brute_force_through_shared_edges_and_vertices() {
        // A tessellated floor with rays aimed exactly at its shared edges and
        // vertices: neighbours tie (or nearly tie) in t, and the box of the
        // winning triangle has zero thickness, so rounding in the slab test matters.
        let mut rng = StdRng::seed_from_u64(17);
        let mut tris = Vec::new();
        for i in 0..16 {
            for j in 0..16 {
                let p = |a: i32, b: i32| {
                    Vec3::new(
                        (i + a) as f32 * 0.25 - 2.0,
                        (j + b) as f32 * 0.25 - 2.0,
                        0.0,
                    )
                };
                tris.push([p(0, 0), p(1, 0), p(1, 1)]);
                tris.push([p(0, 0), p(1, 1), p(0, 1)]);
            }
        }
        let set = TriangleSet::new(&tris, &vec![false; tris.len()]).unwrap();
        let rays: Vec<_> = (0..3000)
            .map(|i| {
                let grid_point = |rng: &mut StdRng| (rng.random_range(0..=16) as f32) * 0.25 - 2.0;
                let (x, y) = (grid_point(&mut rng), grid_point(&mut rng));
                // Vertices, axis-aligned edges and diagonal edges.
                let target = match i % 3 {
                    0 => Vec3::new(x, y, 0.0),
                    1 => Vec3::new(x + 0.125, y, 0.0),
                    _ => Vec3::new(x + 0.125, y + 0.125, 0.0),
                };
                let o = random_in_cube(&mut rng, 3.0) + Vec3::Z * 4.0;
                (o, target - o)
            })
            .collect();
        check_against_brute_force(&set, &rays);
    }

    #[test]
    fn handles_identical_and_invalid_triangles() {
        let tri = [
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(1.0, 0.0, -1.0),
            Vec3::new(0.0, 1.0, -1.0),
        ];
        let nan = [Vec3::splat(f32::NAN); 3];
        let mut tris = vec![nan, nan, [Vec3::ZERO; 3]];
        tris.extend(vec![tri; 1000]);
        let set = TriangleSet::new(&tris, &vec![false; tris.len()]).unwrap();
        let bvh = Bvh::build(&set);
        assert_eq!(bvh.ids.len(), 1000, "never-hit triangles are left out");
        assert!(bvh.nodes.iter().all(|n| n.count as usize <= MAX_LEAF_SIZE));
        let hit = bvh.closest_hit(
            Vec3::new(0.2, 0.2, 0.0),
            Vec3::new(0.0, 0.0, -1.0),
            0.0,
            f32::INFINITY,
            CullMode::None,
        );
        assert_eq!(
            (hit.triangle, hit.t),
            (3, 1.0),
            "tie goes to the smallest valid id"
        );
    }

    #[test]
    fn all_invalid_or_empty_builds_an_empty_tree() {
        let set = TriangleSet::new(&[[Vec3::splat(f32::NAN); 3]], &[true]).unwrap();
        let bvh = Bvh::build(&set);
        assert!(bvh.nodes.is_empty());
        assert!(!bvh
            .closest_hit(Vec3::ZERO, Vec3::X, 0.0, f32::INFINITY, CullMode::None)
            .is_hit());
        assert!(!bvh.any_hit(Vec3::ZERO, Vec3::X, 0.0, f32::INFINITY));
    }

    #[test]
    fn back_faces_of_single_sided_triangles_are_culled() {
        // Two stacked triangles facing +z; the nearer one (from below) is single-sided.
        let tri = |z: f32| {
            [
                Vec3::new(0.0, 0.0, z),
                Vec3::new(1.0, 0.0, z),
                Vec3::new(0.0, 1.0, z),
            ]
        };
        let set = TriangleSet::new(&[tri(1.0), tri(2.0)], &[false, true]).unwrap();
        let bvh = Bvh::build(&set);
        let up = (Vec3::new(0.2, 0.2, 0.0), Vec3::Z);
        let none = bvh.closest_hit(up.0, up.1, 0.0, f32::INFINITY, CullMode::None);
        let culled = bvh.closest_hit(
            up.0,
            up.1,
            0.0,
            f32::INFINITY,
            CullMode::SingleSidedBackFaces,
        );
        assert_eq!(none.triangle, 0);
        assert_eq!(culled.triangle, 1, "double-sided back face is still hit");
        // Shadow rays ignore culling.
        assert!(bvh.any_hit(up.0, up.1, 0.0, 1.5));
    }

    #[test]
    fn rays_from_inside_the_soup_see_both_directions() {
        let mut rng = StdRng::seed_from_u64(11);
        let set = random_soup(&mut rng, 2000, 0.1);
        let bvh = Bvh::build(&set);
        let mut hits = 0;
        for _ in 0..300 {
            let o = Vec3::new(
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.2..0.2),
            );
            let d = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let got = bvh.closest_hit(o, d, 0.0, f32::INFINITY, CullMode::None);
            assert_eq!(
                got,
                brute_force::closest_hit(&set, o, d, 0.0, f32::INFINITY, CullMode::None)
            );
            hits += got.is_hit() as usize;
        }
        assert!(
            hits > 100,
            "rays from inside the soup must mostly hit ({hits})"
        );
    }
}
