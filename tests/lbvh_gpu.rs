//! The GPU LBVH against its CPU mirror (codes, topology, bounds) and its traversal against
//! the CPU BVH (`reference::Bvh`): random soups, closed meshes, degenerate inputs, the
//! continuation rounds, capacity overflow and more than 65535 workgroups of rays.

mod common;

use common::hits::{assert_hits_agree, bit_exact_adapter, check_hit, TestRay};
use common::*;
use glam::Vec3;
use gridrt::internals::camera_grid::GpuTriangles;
use gridrt::internals::lbvh::{cpu, LbvhBuild, LbvhTracer, MAX_TREE_HEIGHT, STEPS_PER_ROUND};
use gridrt::internals::reference::shapes::{icosphere, subdivided_cube, torus};
use gridrt::internals::reference::{Bvh, CullMode, RayHit, TriangleSet};
use gridrt::internals::uniform_grid::Ray;
use rand::Rng;

fn set_of(triangles: &[[Vec3; 3]]) -> TriangleSet {
    TriangleSet::new(triangles, &vec![false; triangles.len()]).unwrap()
}

/// Builds the tree of `set` on the GPU (garbage in its buffers first), growing and redoing
/// on overflow.
fn build(set: &TriangleSet, capacity: u32) -> (LbvhBuild, GpuTriangles) {
    let gpu = gpu();
    let triangles = GpuTriangles::upload(gpu, set).unwrap();
    let mut bvh = LbvhBuild::new(gpu, capacity).unwrap();
    loop {
        for (i, buffer) in [bvh.nodes(), bvh.parents(), bvh.morton_keys()]
            .into_iter()
            .enumerate()
        {
            fill_garbage(buffer, i as u64);
        }
        run_pass(|pass| bvh.record(gpu, pass, triangles.inputs()).unwrap());
        if !bvh.grow_if_overflowed(gpu).unwrap() {
            return (bvh, triangles);
        }
    }
}

/// Checks the GPU tree of `set` against the CPU mirror: the codes bit for bit where the
/// adapter is bit-exact (elsewhere the division in the quantisation may round otherwise, so
/// the mirror starts from the GPU's codes), then the order, topology and bounds exactly.
fn check_tree(what: &str, set: &TriangleSet) -> (LbvhBuild, GpuTriangles) {
    let (bvh, triangles) = build(set, 64);
    let got = bvh.read_tree(gpu()).unwrap();
    assert_eq!(got.keys.len(), set.len(), "{what}: leaf count");
    let mut codes = vec![0; set.len()];
    for (&key, &id) in got.keys.iter().zip(&got.triangles) {
        codes[id as usize] = key;
    }
    if bit_exact_adapter() {
        assert_eq!(codes, cpu::morton_codes(set), "{what}: Morton codes");
    }
    let want = cpu::build_from_codes(set, &codes);
    assert_eq!(got.triangles, want.triangles, "{what}: Morton order");
    assert_eq!(got.parents, want.parents, "{what}: parents");
    for (i, (g, w)) in got.nodes.iter().zip(&want.nodes).enumerate() {
        // By value: min and max may pick either sign of zero.
        assert!(
            g.left == w.left
                && g.right == w.right
                && g.bounds_min == w.bounds_min
                && g.bounds_max == w.bounds_max,
            "{what}: node {i}: GPU {g:?}, CPU {w:?}"
        );
    }
    assert!(cpu::height(&want) <= MAX_TREE_HEIGHT, "{what}: height");
    let mut leaves: Vec<u32> = want
        .nodes
        .iter()
        .filter(|n| n.is_leaf())
        .map(|n| n.left)
        .collect();
    leaves.sort_unstable();
    assert_eq!(leaves, (0..set.len() as u32).collect::<Vec<_>>(), "{what}");
    (bvh, triangles)
}

/// Rays from random points around the box `[-extent, extent]^3`, towards random points in
/// it; some axis-parallel (zero direction components), some with a finite `t_max`.
fn random_rays(seed: u64, count: usize, centre: Vec3, extent: f32) -> Vec<Ray> {
    let mut r = rng(seed);
    (0..count)
        .map(|i| {
            let mut p = |s: f32| {
                centre
                    + Vec3::new(
                        r.random_range(-s..=s),
                        r.random_range(-s..=s),
                        r.random_range(-s..=s),
                    )
            };
            let origin = p(2.5 * extent);
            let mut direction = p(extent) - origin;
            if i % 7 == 0 {
                direction = Vec3::new(direction.x, 0.0, 0.0);
            } else if i % 11 == 0 {
                direction = Vec3::new(0.0, direction.y, direction.z);
            }
            if direction == Vec3::ZERO {
                direction = Vec3::Z;
            }
            let t_max = if i % 5 == 0 { 0.9 } else { f32::INFINITY };
            Ray {
                origin: origin.to_array(),
                t_min: if i % 3 == 0 { 0.1 } else { 0.0 },
                direction: direction.to_array(),
                t_max,
            }
        })
        .collect()
}

fn test_ray(ray: &Ray, cull: CullMode) -> TestRay {
    TestRay {
        origin: Vec3::from_array(ray.origin),
        dir: Vec3::from_array(ray.direction),
        t_min: ray.t_min,
        t_max: ray.t_max,
        cull,
    }
}

/// Closest hits (under `cull`) and any hits of `rays` on the GPU, garbage in the outputs
/// first, growing and redoing on overflow.
fn trace(
    bvh: &LbvhBuild,
    triangles: &GpuTriangles,
    tracer: &mut LbvhTracer,
    rays: &[Ray],
    cull: CullMode,
) -> (Vec<RayHit>, Vec<bool>) {
    let gpu = gpu();
    let none = wgpu::BufferUsages::empty();
    let ray_buffer = gpu.upload("rays", rays, none).unwrap();
    let count = gpu.upload("ray count", &[rays.len() as u32], none).unwrap();
    let batch = gridrt::internals::uniform_grid::RayBatch {
        rays: &ray_buffer,
        ray_count: &count,
    };
    loop {
        fill_garbage(tracer.hits(), 7);
        fill_garbage(tracer.occluded(), 8);
        run_pass(|pass| {
            tracer
                .record_closest_hit(gpu, pass, bvh, triangles.inputs(), batch, cull)
                .unwrap();
            tracer
                .record_any_hit(gpu, pass, bvh, triangles.inputs(), batch)
                .unwrap();
        });
        if !tracer.grow_if_overflowed(gpu).unwrap() {
            break;
        }
    }
    (
        tracer.read_hits(gpu, rays.len()).unwrap(),
        tracer.read_occluded(gpu, rays.len()).unwrap(),
    )
}

/// Traces `rays` through the GPU tree of `set` and checks them against the CPU BVH: closest
/// hits under the rule of `common::hits`, any hits equal to the CPU's on a bit-exact adapter
/// and, everywhere, to whether the GPU's own closest hit without culling hits (rays whose
/// answer rounding decides are checked as ties by `check_hit`). Returns the closest hits.
fn check_trace(
    what: &str,
    set: &TriangleSet,
    built: &(LbvhBuild, GpuTriangles),
    rays: &[Ray],
    steps: u32,
) -> Vec<RayHit> {
    let reference = Bvh::build(set);
    let mut tracer = LbvhTracer::with_steps_per_round(gpu(), 16, steps).unwrap();
    let mut closest = Vec::new();
    for cull in [CullMode::SingleSidedBackFaces, CullMode::None] {
        let (hits, occluded) = trace(&built.0, &built.1, &mut tracer, rays, cull);
        let want: Vec<RayHit> = rays
            .iter()
            .map(|r| {
                let t = test_ray(r, cull);
                reference.closest_hit(t.origin, t.dir, t.t_min, t.t_max, cull)
            })
            .collect();
        assert_hits_agree(
            &format!("{what} {cull:?}"),
            set,
            |i| test_ray(&rays[i], cull),
            &hits,
            &want,
        );
        if cull == CullMode::None {
            for (i, ray) in rays.iter().enumerate() {
                assert_eq!(
                    occluded[i],
                    hits[i].is_hit(),
                    "{what}: ray {i}: any hit against the GPU's closest hit"
                );
                let t = test_ray(ray, cull);
                let cpu_any = reference.any_hit(t.origin, t.dir, t.t_min, t.t_max);
                if bit_exact_adapter() {
                    assert_eq!(occluded[i], cpu_any, "{what}: ray {i}: any hit");
                }
            }
            closest = hits;
        }
    }
    closest
}

#[test]
fn random_soups_match_the_mirror_and_the_cpu_bvh() {
    for (seed, count, size) in [(1u64, 300usize, 0.3f32), (2, 3000, 0.05), (3, 37, 1.0)] {
        let set = random_soup(seed, count, size);
        let what = format!("soup {seed}");
        let built = check_tree(&what, &set);
        let hits = check_trace(
            &what,
            &set,
            &built,
            &random_rays(seed, 3000, Vec3::ZERO, 1.0),
            STEPS_PER_ROUND,
        );
        assert!(
            hits.iter().filter(|h| h.is_hit()).count() > 300,
            "{what}: hits"
        );
    }
}

#[test]
fn closed_meshes_match_the_cpu_bvh_from_outside_and_inside() {
    let centre = Vec3::new(100.0, -20.0, 5.0);
    for (name, mesh) in [
        ("icosphere", icosphere(centre, 1.0, 3)),
        ("torus", torus(centre, 1.0, 0.35, 32, 16)),
        ("cube", subdivided_cube(centre, 0.8, 6)),
    ] {
        let set = set_of(&mesh);
        let built = check_tree(name, &set);
        let mut rays = random_rays(4, 2000, centre, 1.0);
        // From the centre outwards: every one of these must hit.
        rays.extend(random_rays(5, 500, Vec3::ZERO, 1.0).iter().map(|r| Ray {
            origin: centre.to_array(),
            t_min: 0.0,
            t_max: f32::INFINITY,
            ..*r
        }));
        let hits = check_trace(name, &set, &built, &rays, STEPS_PER_ROUND);
        // The torus's centre lies in its hole.
        if name != "torus" {
            assert!(
                hits[2000..].iter().all(|h| h.is_hit()),
                "{name}: from inside"
            );
        }
    }
}

#[test]
fn degenerate_inputs_match_the_mirror_and_the_cpu_bvh() {
    let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let nan = [Vec3::splat(f32::NAN); 3];
    let flat = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
    let mut r = rng(9);
    let cases: Vec<(&str, Vec<[Vec3; 3]>)> = vec![
        ("zero triangles", vec![]),
        ("one triangle", vec![tri]),
        ("two triangles", vec![tri, tri.map(|p| p + Vec3::Z)]),
        // Every centroid equal: every code equal, the tree is split by index alone.
        ("all centroids equal", vec![tri; 1000]),
        // A few clusters of tiny triangles: many equal codes in runs.
        (
            "duplicate codes",
            (0..777)
                .map(|i| {
                    let c = Vec3::new((i % 3) as f32, (i % 5) as f32, 0.0);
                    let j = Vec3::splat(r.random_range(0.0..1e-6));
                    [c + j, c + Vec3::X * 1e-4, c + Vec3::Y * 1e-4]
                })
                .collect(),
        ),
        // Codes in a geometric progression: a deep, lopsided tree.
        (
            "geometric positions",
            (0..60)
                .map(|i| tri.map(|p| p * 1e-3 + Vec3::splat(1.5f32.powi(i) * 1e-6)))
                .collect(),
        ),
        (
            "invalid triangles",
            (0..500)
                .map(|i| match i % 4 {
                    0 => nan,
                    1 => flat,
                    _ => tri.map(|p| p * 0.1 + Vec3::new(i as f32 * 1e-3, 0.0, 0.0)),
                })
                .collect(),
        ),
        ("only invalid triangles", vec![nan, flat, nan]),
    ];
    for (what, tris) in cases {
        let set = set_of(&tris);
        let built = check_tree(what, &set);
        let hits = check_trace(
            what,
            &set,
            &built,
            &random_rays(10, 1000, Vec3::splat(0.3), 1.0),
            STEPS_PER_ROUND,
        );
        assert!(
            hits.iter()
                .all(|h| !h.is_hit() || set.is_hittable(h.triangle)),
            "{what}: an invalid triangle was hit"
        );
    }
}

#[test]
fn continuation_rounds_give_the_hits_of_one_round() {
    // Three nodes a round: rays go through many rounds, each resuming from a saved stack.
    let set = random_soup(11, 400, 0.2);
    let built = check_tree("soup", &set);
    let rays = random_rays(12, 1500, Vec3::ZERO, 1.0);
    let one_round = check_trace("one round", &set, &built, &rays, STEPS_PER_ROUND);
    let many_rounds = check_trace("three steps a round", &set, &built, &rays, 3);
    let bits = |h: &[RayHit]| h.iter().map(common::hits::hit_bits).collect::<Vec<_>>();
    assert_eq!(
        bits(&one_round),
        bits(&many_rounds),
        "same hits, bit for bit"
    );
}

#[test]
fn capacities_overflow_and_grow() {
    let gpu = gpu();
    let set = random_soup(13, 500, 0.2);
    let triangles = GpuTriangles::upload(gpu, &set).unwrap();
    let mut bvh = LbvhBuild::new(gpu, 100).unwrap();
    run_pass(|pass| bvh.record(gpu, pass, triangles.inputs()).unwrap());
    assert_eq!(bvh.read_overflow(gpu).unwrap(), 500);
    assert!(
        bvh.read_tree(gpu).unwrap().nodes.is_empty(),
        "overflow builds nothing"
    );
    assert!(bvh.grow_if_overflowed(gpu).unwrap());
    assert!(bvh.triangle_capacity() >= 500);
    run_pass(|pass| bvh.record(gpu, pass, triangles.inputs()).unwrap());
    assert!(!bvh.grow_if_overflowed(gpu).unwrap());
    let rays = random_rays(14, 300, Vec3::ZERO, 1.0);
    // A tracer for 16 rays grows to 300 inside `check_trace`'s loop.
    check_trace("grown", &set, &(bvh, triangles), &rays, STEPS_PER_ROUND);
}

#[test]
fn more_than_65535_workgroups_of_rays_fold_into_2d() {
    // 64 rays a workgroup: 4194300 rays (all one 128 MiB binding holds, lavapipe's limit) need
    // 65536 workgroups, folded into two rows of 32768, the last one partly idle. A grid of
    // rays straight down onto two triangles.
    let count = 4_194_300;
    let side = 2048;
    let set = set_of(&[
        [Vec3::ZERO, Vec3::X, Vec3::Y],
        [Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
    ]);
    let built = build(&set, 4);
    let rays: Vec<Ray> = (0..count)
        .map(|i| Ray {
            origin: [
                ((i % side) as f32 + 0.5) / side as f32,
                ((i / side) as f32 + 0.5) / (count / side + 1) as f32,
                1.0,
            ],
            t_min: 0.0,
            direction: [0.0, 0.0, -1.0],
            t_max: f32::INFINITY,
        })
        .collect();
    let mut tracer = LbvhTracer::new(gpu(), count as u32).unwrap();
    let (hits, occluded) = trace(&built.0, &built.1, &mut tracer, &rays, CullMode::None);
    let reference = Bvh::build(&set);
    for (i, ray) in rays.iter().enumerate() {
        let t = test_ray(ray, CullMode::None);
        let want = reference.closest_hit(t.origin, t.dir, t.t_min, t.t_max, CullMode::None);
        if let Err(e) = check_hit(&set, &t, &hits[i], &want) {
            panic!("ray {i}: {e}");
        }
        assert!(hits[i].is_hit() && occluded[i], "ray {i} hits the square");
    }
}

#[test]
fn the_shared_dragon_matches_the_mirror_and_the_cpu_bvh() {
    // A real mesh of 203k triangles (deep runs of near codes); skipped without the shared
    // scenes (`../shared/scenes`, or the folder `GRIDRT_SCENES` names).
    let root = std::env::var("GRIDRT_SCENES")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|_| {
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes")
        });
    let path = root.join("dragon/dragon_203k.obj");
    if !path.exists() {
        println!("skipping: {} not found", path.display());
        return;
    }
    let scene = gridrt::scene::Scene::load(&path).unwrap();
    let tris = scene.world_triangles(0.0);
    let set = set_of(&tris);
    let built = check_tree("dragon", &set);
    let (lo, hi) = tris.iter().flatten().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let rays = random_rays(15, 4000, (lo + hi) * 0.5, (hi - lo).max_element() * 0.5);
    let hits = check_trace("dragon", &set, &built, &rays, STEPS_PER_ROUND);
    assert!(
        hits.iter().filter(|h| h.is_hit()).count() > 400,
        "dragon: hits"
    );
}

/// `count` slivers 2 * `radius` long through one point (tests/accel.rs's hedgehog) over a
/// ground square: every ray near the centre enters nearly every box of the tree.
fn hedgehog(count: usize, radius: f32) -> Vec<[Vec3; 3]> {
    let mut tris = vec![
        [
            Vec3::new(-50.0, 0.0, -50.0),
            Vec3::new(50.0, 0.0, 50.0),
            Vec3::new(50.0, 0.0, -50.0),
        ],
        [
            Vec3::new(-50.0, 0.0, -50.0),
            Vec3::new(-50.0, 0.0, 50.0),
            Vec3::new(50.0, 0.0, 50.0),
        ],
    ];
    for i in 0..count {
        let a = i as f32 * std::f32::consts::PI / count as f32;
        let (s, c) = a.sin_cos();
        let z = 0.2 * (i as f32 / count as f32 - 0.5);
        tris.push([
            Vec3::new(radius * c, 1.0 + radius * s, z),
            Vec3::new(-radius * c, 1.0 - radius * s, z),
            Vec3::new(0.01 * s, 1.0 - 0.01 * c, z + 0.01),
        ]);
    }
    tris
}

#[test]
fn walks_through_every_box_of_a_hedgehog_match_the_cpu_bvh() {
    // Rays towards the centre visit nearly all 40003 nodes: full rounds of the most steps a
    // round allows. With 32768 steps lavapipe's loop limit cut the walks short (misses).
    let set = set_of(&hedgehog(20_000, 4.0));
    let built = check_tree("hedgehog", &set);
    let eye = Vec3::new(0.3, 1.2, 4.0);
    let side = 24;
    let rays: Vec<Ray> = (0..side * side)
        .map(|i| {
            let p = Vec3::new(
                ((i % side) as f32 + 0.5) / side as f32 * 3.0 - 1.5,
                ((i / side) as f32 + 0.5) / side as f32 * 3.0 - 0.5,
                0.0,
            );
            Ray {
                origin: eye.to_array(),
                t_min: 0.0,
                direction: (p - eye).to_array(),
                t_max: f32::INFINITY,
            }
        })
        .collect();
    let hits = check_trace("hedgehog", &set, &built, &rays, STEPS_PER_ROUND);
    assert!(hits.iter().all(|h| h.is_hit()), "the ground lies behind");
}
