//! CPU walks of a uniform grid and an LBVH that count cells, nodes and triangle tests per ray
//! (the reproduction bench's counters; tested by `tests/bench_walk.rs`). The grid walk stops
//! as IVW does, the tree walk orders children as `lbvh_traverse.wgsl`; both use the crate's
//! watertight test and the shared hit rule, so their hits are the GPU tracers'.

use glam::Vec3;
use gridrt::internals::lbvh::cpu::CpuLbvh;
use gridrt::internals::reference::{intersect_triangle, CullMode, WatertightRay};
use gridrt::internals::uniform_grid::{Ray, UniformGridInfo};

/// Walks of a uniform grid and an LBVH (the GPU-built ones, read back) ray by ray with the
/// watertight test, counting what they visit.
pub struct Walker<'a> {
    /// The grid's resolution and bounds.
    pub info: UniformGridInfo,
    /// Per cell (x fastest, then y, then z), the triangles binned into it.
    pub cells: Vec<Vec<u32>>,
    /// The tree.
    pub tree: CpuLbvh,
    /// World-space corners by triangle id.
    pub triangles: &'a [[Vec3; 3]],
    /// Per triangle, whether both sides are hit.
    pub double_sided: Vec<bool>,
}

/// What one walk visited and found.
pub struct Walk {
    /// Cells entered (grid) or nodes whose box was tested (LBVH).
    pub visited: u32,
    /// Ray-triangle tests.
    pub tested: u32,
    /// The closest triangle hit, or some triangle hit for an any-hit walk.
    pub hit: Option<u32>,
}

impl Walker<'_> {
    /// Tests `triangle` against `ray` between `t_min` and `best`; updates `best` on a hit.
    fn test(
        &self,
        ray: &(WatertightRay, Ray),
        triangle: u32,
        cull: CullMode,
        best: &mut (f32, Option<u32>),
    ) -> bool {
        let culled = cull.culled_face(self.double_sided[triangle as usize]);
        let corners = self.triangles[triangle as usize];
        match intersect_triangle(&ray.0, corners, ray.1.t_min, best.0, culled) {
            Some(hit) => {
                *best = (hit.t, Some(triangle));
                true
            }
            None => false,
        }
    }

    /// A 3D-DDA walk of the uniform grid that stops as IVW does: at the first hit for any
    /// hit, else once the closest hit lies before the cell's exit.
    pub fn grid(&self, ray: &Ray, any_hit: bool, cull: CullMode) -> Walk {
        let info = &self.info;
        let (o, d) = (Vec3::from(ray.origin), Vec3::from(ray.direction));
        let dims = glam::UVec3::from(info.dims);
        let size = Vec3::from(info.cell_size);
        let lo = Vec3::from(info.origin);
        let hi = lo + size * dims.as_vec3();
        let inv = d.recip();
        let (t0, t1) = ((lo - o) * inv, (hi - o) * inv);
        let enter = t0.min(t1).max_element().max(ray.t_min);
        let exit = t0.max(t1).min_element().min(ray.t_max);
        let mut walk = Walk {
            visited: 0,
            tested: 0,
            hit: None,
        };
        // Negated, so a NaN bound (a ray in the plane of a face) misses too.
        #[allow(clippy::neg_cmp_op_on_partial_ord)]
        if !(enter <= exit) {
            return walk;
        }
        let start = ((o + d * enter - lo) / size).floor();
        let mut cell = start
            .max(Vec3::ZERO)
            .min((dims - glam::UVec3::ONE).as_vec3())
            .as_ivec3();
        let step = d.signum().as_ivec3();
        let upper = (cell + step.max(glam::IVec3::ZERO)).as_vec3();
        let mut t_next = (lo + upper * size - o) * inv;
        let delta = (size * inv).abs();
        let prepared = (WatertightRay::new(o, d), *ray);
        let mut best = (ray.t_max, None);
        for _ in 0..info.dims.iter().sum::<u32>() + 3 {
            walk.visited += 1;
            let index =
                cell.x as u32 + info.dims[0] * (cell.y as u32 + info.dims[1] * cell.z as u32);
            for &triangle in &self.cells[index as usize] {
                walk.tested += 1;
                if self.test(&prepared, triangle, cull, &mut best) && any_hit {
                    walk.hit = best.1;
                    return walk;
                }
            }
            let axis = if t_next.x <= t_next.y && t_next.x <= t_next.z {
                0
            } else if t_next.y <= t_next.z {
                1
            } else {
                2
            };
            if best.0 <= t_next[axis] || t_next[axis] > exit {
                break;
            }
            cell[axis] += step[axis];
            t_next[axis] += delta[axis];
            if cell[axis] < 0 || cell[axis] >= info.dims[axis] as i32 {
                break;
            }
        }
        walk.hit = best.1;
        walk
    }

    /// A stack walk of the LBVH, nearer child first, as `lbvh_traverse.wgsl` orders it.
    pub fn bvh(&self, ray: &Ray, any_hit: bool, cull: CullMode) -> Walk {
        let nodes = &self.tree.nodes;
        let (o, d) = (Vec3::from(ray.origin), Vec3::from(ray.direction));
        let inv = d.recip();
        let prepared = (WatertightRay::new(o, d), *ray);
        let mut best = (ray.t_max, None);
        let entry = |node: usize, best: f32| {
            let n = &nodes[node];
            let (t0, t1) = (
                (Vec3::from(n.bounds_min) - o) * inv,
                (Vec3::from(n.bounds_max) - o) * inv,
            );
            let enter = t0.min(t1).max_element().max(ray.t_min);
            let exit = t0.max(t1).min_element().min(best);
            (enter <= exit).then_some(enter)
        };
        let mut walk = Walk {
            visited: 0,
            tested: 0,
            hit: None,
        };
        let mut stack = if nodes.is_empty() {
            vec![]
        } else {
            vec![0usize]
        };
        while let Some(node) = stack.pop() {
            walk.visited += 1;
            if entry(node, best.0).is_none() {
                continue;
            }
            let n = nodes[node];
            if n.is_leaf() {
                walk.tested += 1;
                if self.test(&prepared, n.left, cull, &mut best) && any_hit {
                    break;
                }
                continue;
            }
            let (left, right) = (n.left as usize, n.right as usize);
            let key = |c: usize| entry(c, best.0).unwrap_or(f32::INFINITY);
            let (near, far) = if key(left) <= key(right) {
                (left, right)
            } else {
                (right, left)
            };
            stack.push(far);
            stack.push(near);
        }
        walk.hit = best.1;
        walk
    }
}
