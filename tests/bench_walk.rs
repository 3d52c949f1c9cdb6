//! The reproduction bench's counting walks (`benches/common/walk.rs`) find the reference's
//! hits, on a uniform grid binned by the build's CPU mirror and on the LBVH's CPU mirror, and
//! count what a walk must visit. No GPU.

#[path = "../benches/common/walk.rs"]
#[allow(dead_code)]
mod walk;

use glam::Vec3;
use gridrt::internals::lbvh::cpu as lbvh_cpu;
use gridrt::internals::reference::{brute_force, CullMode, TriangleSet};
use gridrt::internals::uniform_grid::{cpu as grid_cpu, Ray, UniformGridParams, MAX_AXIS_CELLS};
use rand::{Rng, SeedableRng};
use walk::Walker;

/// A walker over `triangles` with a grid of about `cells_per_triangle` cells a triangle.
fn walker(triangles: &[[Vec3; 3]], cells_per_triangle: u32, double_sided: bool) -> Walker<'_> {
    let n = triangles.len() as u32;
    let bounds = triangles
        .iter()
        .flatten()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let params = UniformGridParams {
        triangle_count: n,
        target_cells: n * cells_per_triangle,
        max_cells: 1 << 20,
        fixed_resolution: 0,
        max_axis_cells: MAX_AXIS_CELLS,
        pair_capacity: u32::MAX,
        contraction_guard: 0,
        _pad: 0,
    };
    let info = grid_cpu::resolve(bounds, &params);
    let (cells, _) = grid_cpu::bin_triangles(&info, triangles, &vec![true; triangles.len()]);
    let flags = vec![double_sided; triangles.len()];
    let set = TriangleSet::new(triangles, &flags).unwrap();
    Walker {
        info,
        cells,
        tree: lbvh_cpu::build(&set),
        triangles,
        double_sided: flags,
    }
}

fn soup(rng: &mut impl Rng, count: usize) -> Vec<[Vec3; 3]> {
    let point = |rng: &mut dyn rand::RngCore| {
        Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    };
    (0..count)
        .map(|_| {
            let centre = point(rng) * 4.0;
            [
                centre + point(rng),
                centre + point(rng),
                centre + point(rng),
            ]
        })
        .collect()
}

fn random_ray(rng: &mut impl Rng) -> Ray {
    let v = |rng: &mut dyn rand::RngCore, s: f32| {
        Vec3::new(
            rng.random_range(-s..s),
            rng.random_range(-s..s),
            rng.random_range(-s..s),
        )
    };
    let origin = v(rng, 8.0);
    // Aimed at the soup, so most rays hit something.
    let direction = (v(rng, 3.0) - origin).normalize();
    Ray {
        origin: origin.to_array(),
        t_min: 0.0,
        direction: direction.to_array(),
        t_max: f32::INFINITY,
    }
}

#[test]
fn walks_find_the_reference_hits() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    let triangles = soup(&mut rng, 400);
    for (cells_per_triangle, double_sided) in [(1, true), (4, false), (16, true)] {
        let walker = walker(&triangles, cells_per_triangle, double_sided);
        let flags = vec![double_sided; triangles.len()];
        let set = TriangleSet::new(&triangles, &flags).unwrap();
        let (mut hits, mut tests_saved) = (0, 0);
        for _ in 0..400 {
            let ray = random_ray(&mut rng);
            let (o, d) = (Vec3::from(ray.origin), Vec3::from(ray.direction));
            let cull = CullMode::SingleSidedBackFaces;
            let want = brute_force::closest_hit(&set, o, d, ray.t_min, ray.t_max, cull);
            let want = want.is_hit().then_some(want.triangle);
            let grid = walker.grid(&ray, false, cull);
            let bvh = walker.bvh(&ray, false, cull);
            assert_eq!(grid.hit, want, "grid walk, {ray:?}");
            assert_eq!(bvh.hit, want, "tree walk, {ray:?}");
            let occluded = want.is_some();
            assert_eq!(walker.grid(&ray, true, cull).hit.is_some(), occluded);
            assert_eq!(walker.bvh(&ray, true, cull).hit.is_some(), occluded);
            hits += usize::from(occluded);
            // A walk tests at most every binned pair, and visits a tree node at most once.
            let pairs: usize = walker.cells.iter().map(Vec::len).sum();
            assert!(grid.tested as usize <= pairs);
            assert!(bvh.visited as usize <= walker.tree.nodes.len());
            assert!(grid.visited >= 1 || grid.hit.is_none());
            tests_saved += usize::from((bvh.tested as usize) < triangles.len());
        }
        assert!(hits > 100, "{hits} of 400 rays hit");
        assert!(tests_saved > 300, "the tree walk prunes: {tests_saved}");
    }
}

#[test]
fn counts_of_a_ray_along_a_row_of_cells() {
    // Four unit cubes' worth of grid along x, one small triangle in the last cell only.
    let far = [
        Vec3::new(3.5, 0.2, 0.2),
        Vec3::new(3.8, 0.8, 0.3),
        Vec3::new(3.6, 0.4, 0.9),
    ];
    let corner_a = [
        Vec3::ZERO,
        Vec3::new(0.01, 0.0, 0.0),
        Vec3::new(0.0, 0.01, 0.0),
    ];
    let corner_b = [
        Vec3::ONE,
        Vec3::new(0.99, 1.0, 1.0),
        Vec3::new(4.0, 1.0, 1.0),
    ];
    let triangles = [far, corner_a, corner_b];
    let mut walker = walker(&triangles, 1, true);
    // Rebin onto an explicit 4 x 1 x 1 grid over [0, 4] x [0, 1] x [0, 1].
    walker.info.origin = [0.0; 3];
    walker.info.dims = [4, 1, 1];
    walker.info.cell_count = 4;
    walker.info.cell_size = [1.0; 3];
    walker.info.inv_cell_size = [1.0; 3];
    walker.cells = vec![vec![], vec![], vec![], vec![0]];
    let ray = Ray {
        origin: [-1.0, 0.5, 0.5],
        t_min: 0.0,
        direction: [1.0, 0.0, 0.0],
        t_max: f32::INFINITY,
    };
    let walk = walker.grid(&ray, false, CullMode::None);
    assert_eq!((walk.visited, walk.tested, walk.hit), (4, 1, Some(0)));
    // Stopped by t_max before the last cell: three cells, no test.
    let short = Ray { t_max: 3.5, ..ray };
    let walk = walker.grid(&short, false, CullMode::None);
    assert_eq!((walk.visited, walk.tested, walk.hit), (3, 0, None));
    // A ray that misses the grid's box enters no cell.
    let above = Ray {
        origin: [-1.0, 5.0, 0.5],
        ..ray
    };
    let walk = walker.grid(&above, false, CullMode::None);
    assert_eq!((walk.visited, walk.tested, walk.hit), (0, 0, None));
}
