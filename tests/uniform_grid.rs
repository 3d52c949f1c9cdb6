//! The uniform grid build against its CPU mirror, and the IVW and EC tracers (through
//! `Tracer`) against the CPU BVH, hit by hit: the same triangle, or a tie or a grazing ray
//! verified in f64 (see `agrees`). Also the `gridrt trace` command and its file errors.

mod common;

use common::{gpu, rng, ScratchDir};
use glam::Vec3;
use gridrt::internals::reference::{Bvh, CullMode, RayHit, TriangleSet};
use gridrt::internals::uniform_grid::{
    cpu, Ray, RayBatch, Resolution, UniformGridParams, MAX_AXIS_CELLS,
};
use gridrt::trace::{Secondary, Tracer, TracerOptions};
use rand::Rng;

fn random_point(r: &mut impl Rng, lo: Vec3, hi: Vec3) -> Vec3 {
    Vec3::new(
        r.random_range(lo.x..=hi.x),
        r.random_range(lo.y..=hi.y),
        r.random_range(lo.z..=hi.z),
    )
}

/// `count` triangles with centres in the box and corners within `size` of them.
fn soup(seed: u64, count: usize, lo: Vec3, hi: Vec3, size: f32) -> Vec<[Vec3; 3]> {
    let mut r = rng(seed);
    (0..count)
        .map(|_| {
            let c = random_point(&mut r, lo, hi);
            let s = Vec3::splat(size);
            [
                c + random_point(&mut r, -s, s),
                c + random_point(&mut r, -s, s),
                c + random_point(&mut r, -s, s),
            ]
        })
        .collect()
}

/// Rays of every kind over the box `lo..hi`: from outside aimed in, from inside in random
/// directions, axis-parallel, through grid corners and edges, short t_max, starting on a
/// triangle, negative t_min.
fn rays_for(seed: u64, triangles: &[[Vec3; 3]], lo: Vec3, hi: Vec3, count: usize) -> Vec<Ray> {
    let mut r = rng(seed);
    let centre = (lo + hi) * 0.5;
    let radius = (hi - lo).length().max(1e-3);
    let mut rays = Vec::with_capacity(count);
    let ray = |o: Vec3, d: Vec3, t_min: f32, t_max: f32| Ray {
        origin: o.to_array(),
        t_min,
        direction: d.to_array(),
        t_max,
    };
    for i in 0..count {
        let inside = random_point(&mut r, lo, hi);
        let axis = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z][i % 6];
        let unit = Vec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        )
        .normalize_or(Vec3::X);
        rays.push(match i % 8 {
            0 | 1 => {
                let o = centre + unit * radius * 2.0;
                ray(
                    o,
                    (inside - o) * r.random_range(0.1..10.0),
                    0.0,
                    f32::INFINITY,
                )
            }
            2 => ray(inside, unit * r.random_range(0.1..10.0), 0.0, f32::INFINITY),
            3 => ray(inside - axis * radius * 2.0, axis, 0.0, f32::INFINITY),
            4 => {
                // Through the box's corners and edge midpoints, where cell boundaries meet.
                let pick = |k: u32, a: f32, b: f32| [a, b, (a + b) * 0.5][(k % 3) as usize];
                let k: u32 = r.random();
                let target = Vec3::new(
                    pick(k, lo.x, hi.x),
                    pick(k / 3, lo.y, hi.y),
                    pick(k / 9, lo.z, hi.z),
                );
                let o = centre + unit * radius * 2.0;
                ray(o, target - o, 0.0, f32::INFINITY)
            }
            5 => {
                let o = centre + unit * radius * 2.0;
                ray(o, inside - o, 0.0, r.random_range(0.0..1.0))
            }
            6 => {
                // From a point on a triangle.
                let [a, b, c] = triangles[r.random_range(0..triangles.len())];
                let (u, v) = (r.random_range(0.0..0.5), r.random_range(0.0..0.5));
                ray(a + (b - a) * u + (c - a) * v, unit, 0.0, f32::INFINITY)
            }
            _ => ray(inside, unit, -radius, radius),
        });
    }
    rays
}

/// (t, u, v) of the ray and triangle in f64 (Moeller-Trumbore), with no range checks.
fn hit_f64(tri: [Vec3; 3], ray: &Ray) -> (f64, f64, f64) {
    let [a, b, c] = tri.map(|p| p.as_dvec3());
    let o = Vec3::from(ray.origin).as_dvec3();
    let d = Vec3::from(ray.direction).as_dvec3();
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    (e2.dot(q) / det, u, v)
}

/// How far a hit on `tri` is from the edge of acceptance: its smallest barycentric, or
/// 0 when its t lies within the rounding bound of t_min or t_max.
fn margin_f64(tri: [Vec3; 3], ray: &Ray) -> f64 {
    let (t, u, v) = hit_f64(tri, ray);
    let near = |limit: f32| limit.is_finite() && (t - limit as f64).abs() <= t_tolerance(ray, t);
    if near(ray.t_min) || near(ray.t_max) {
        return 0.0;
    }
    // The test's f32 corners (translated to the ray origin) carry rounding of the corners'
    // magnitude relative to the triangle's size (large far from the origin).
    let [a, b, c] = tri.map(|p| p.as_dvec3());
    let size = (b - a).cross(c - a).length().sqrt().max(1e-30);
    let magnitude = a.abs().max(b.abs()).max(c.abs()).max_element();
    let rounding = 64.0 * f32::EPSILON as f64 * magnitude / size;
    (u.abs().min(v.abs()).min((1.0 - u - v).abs()) - rounding).max(0.0)
}

/// How close to an edge (barycentric) or to t_min/t_max a hit may be for f32 rounding to
/// decide it.
const GRAZING: f64 = 1e-5;

/// The rounding a t computed in f32 may carry: 64 ulps of t plus of the origin's distance
/// in units of the direction (the test works in f32 coordinates of the world's magnitude, and
/// backends round products differently: llvmpipe's GL contracts them into FMAs).
fn t_tolerance(ray: &Ray, t: f64) -> f64 {
    let o = Vec3::from(ray.origin).length() as f64 + 1.0;
    let d = Vec3::from(ray.direction).length() as f64;
    64.0 * f32::EPSILON as f64 * (t.abs() + o / d)
}

/// Whether a GPU hit agrees with the CPU BVH's: the same triangle (t within the rounding
/// bound), or a tie within that bound in f64, or a hit/miss difference on a grazing ray.
fn agrees(triangles: &[[Vec3; 3]], ray: &Ray, gpu: &RayHit, cpu: &RayHit) -> bool {
    if gpu.triangle == cpu.triangle {
        return !gpu.is_hit() || ((gpu.t - cpu.t).abs() as f64) <= t_tolerance(ray, cpu.t as f64);
    }
    match (gpu.is_hit(), cpu.is_hit()) {
        (true, true) => {
            let tg = hit_f64(triangles[gpu.triangle as usize], ray).0;
            let tc = hit_f64(triangles[cpu.triangle as usize], ray).0;
            (tg - tc).abs() <= t_tolerance(ray, tc)
                || margin_f64(triangles[gpu.triangle as usize], ray) < GRAZING
                || margin_f64(triangles[cpu.triangle as usize], ray) < GRAZING
        }
        (true, false) => margin_f64(triangles[gpu.triangle as usize], ray) < GRAZING,
        (false, true) => margin_f64(triangles[cpu.triangle as usize], ray) < GRAZING,
        (false, false) => true,
    }
}

fn reference_hits(triangles: &[[Vec3; 3]], rays: &[Ray]) -> (Vec<RayHit>, Vec<bool>) {
    let set = TriangleSet::new(triangles, &vec![true; triangles.len()]).unwrap();
    let bvh = Bvh::build(&set);
    rays.iter()
        .map(|r| {
            let (o, d) = (Vec3::from(r.origin), Vec3::from(r.direction));
            (
                bvh.closest_hit(o, d, r.t_min, r.t_max, CullMode::None),
                bvh.any_hit(o, d, r.t_min, r.t_max),
            )
        })
        .unzip()
}

/// Traces `rays` with IVW and EC and checks every hit and any-hit flag against the BVH;
/// returns the grid's (candidates, pairs).
fn check_tracers(
    name: &str,
    triangles: &[[Vec3; 3]],
    rays: &[Ray],
    options: TracerOptions,
) -> (u32, u32) {
    let (closest, any) = reference_hits(triangles, rays);
    let mut counts = (0, 0);
    for secondary in [Secondary::Ivw, Secondary::Ec] {
        let mut tracer = Tracer::new(
            gpu(),
            TracerOptions {
                secondary,
                ..options
            },
        )
        .unwrap();
        tracer.load_triangles(triangles).unwrap();
        let stats = tracer.grid_stats().unwrap();
        counts = (stats.candidates, stats.pairs);
        let hits = tracer.closest_hits(rays).unwrap();
        let mut ties = 0;
        for (i, ((g, c), ray)) in hits.iter().zip(&closest).zip(rays).enumerate() {
            assert!(
                agrees(triangles, ray, g, c),
                "{name} {secondary:?} ray {i} {ray:?}: GPU {g:?}, BVH {c:?} (grid {:?})",
                stats.info
            );
            ties += usize::from(g.triangle != c.triangle);
        }
        let flags = tracer.any_hits(rays).unwrap();
        for (i, ((&g, &c), ray)) in flags.iter().zip(&any).zip(rays).enumerate() {
            if g != c {
                // Only a grazing hit may flip the flag.
                let grazing = triangles.iter().any(|&tri| {
                    let (t, u, v) = hit_f64(tri, ray);
                    let slack = 0.5;
                    t.is_finite()
                        && t > ray.t_min as f64 - t_tolerance(ray, t)
                        && t < ray.t_max as f64 + t_tolerance(ray, t)
                        && u > -slack
                        && v > -slack
                        && u + v < 1.0 + slack
                        && margin_f64(tri, ray) < GRAZING
                });
                assert!(
                    grazing,
                    "{name} {secondary:?} any-hit ray {i} {ray:?}: GPU {g}, BVH {c}"
                );
            }
        }
        eprintln!(
            "{name} {secondary:?}: {} rays, {} hits, {ties} ties/grazing, grid {:?}, {} candidates, {} pairs",
            rays.len(),
            closest.iter().filter(|h| h.is_hit()).count(),
            stats.info.dims,
            stats.candidates,
            stats.pairs
        );
    }
    counts
}

#[test]
fn random_soup_hits_match_the_bvh() {
    let (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
    let triangles = soup(1, 2000, lo, hi, 0.15);
    let rays = rays_for(2, &triangles, lo, hi, 1200);
    let (candidates, pairs) = check_tracers("soup", &triangles, &rays, TracerOptions::default());
    assert!(
        pairs < candidates,
        "the overlap test rejects some candidates"
    );
}

#[test]
fn crowded_cell_and_small_step_budget() {
    // Thousands of triangles in one cell of a fixed 4^3 grid, and walks paused every 7 steps.
    let mut triangles = soup(3, 3000, Vec3::splat(-0.05), Vec3::splat(0.05), 0.02);
    triangles.extend(soup(4, 50, Vec3::splat(-1.0), Vec3::splat(1.0), 0.2));
    let rays = rays_for(5, &triangles, Vec3::splat(-0.3), Vec3::splat(0.3), 400);
    for options in [
        TracerOptions {
            resolution: Resolution::Fixed(4),
            ..Default::default()
        },
        TracerOptions {
            step_budget: 7,
            ..Default::default()
        },
    ] {
        check_tracers("crowded", &triangles, &rays, options);
    }
}

#[test]
fn one_cell_grid_one_triangle_and_big_triangles() {
    let big = soup(6, 40, Vec3::splat(-1.0), Vec3::splat(1.0), 3.0);
    let rays = rays_for(7, &big, Vec3::splat(-1.0), Vec3::splat(1.0), 500);
    check_tracers(
        "one cell",
        &big,
        &rays,
        TracerOptions {
            resolution: Resolution::Fixed(1),
            ..Default::default()
        },
    );
    check_tracers("big triangles", &big, &rays, TracerOptions::default());
    let one = vec![[
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ]];
    let rays = rays_for(8, &one, Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), 400);
    check_tracers("one triangle", &one, &rays, TracerOptions::default());
}

#[test]
fn flat_scene_and_scene_far_from_the_origin() {
    // Every triangle in the plane y = 0.5.
    let flat: Vec<[Vec3; 3]> = soup(9, 500, Vec3::splat(-1.0), Vec3::splat(1.0), 0.1)
        .into_iter()
        .map(|t| t.map(|p| Vec3::new(p.x, 0.5, p.z)))
        .collect();
    let rays = rays_for(
        10,
        &flat,
        Vec3::new(-1.0, 0.5, -1.0),
        Vec3::new(1.0, 0.5, 1.0),
        800,
    );
    check_tracers("flat", &flat, &rays, TracerOptions::default());
    let offset = Vec3::new(20000.0, -35000.0, 12000.0);
    let far: Vec<[Vec3; 3]> = soup(11, 500, Vec3::splat(-1.0), Vec3::splat(1.0), 0.1)
        .into_iter()
        .map(|t| t.map(|p| p * 10.0 + offset))
        .collect();
    let rays = rays_for(12, &far, offset - 10.0, offset + 10.0, 800);
    check_tracers("far", &far, &rays, TracerOptions::default());
}

/// The GPU build's cells equal the CPU mirror's binning on the GPU's resolved grid, and that
/// grid is the mirror's resolution (dims within one cell: log2/exp2 may differ by ulps).
#[test]
fn build_matches_the_cpu_mirror() {
    let scenes: Vec<(&str, Vec<[Vec3; 3]>, Resolution)> = vec![
        (
            "soup",
            soup(20, 700, Vec3::splat(-1.0), Vec3::splat(1.0), 0.2),
            Resolution::default(),
        ),
        (
            "big",
            soup(21, 30, Vec3::splat(-1.0), Vec3::splat(1.0), 2.0),
            Resolution::Density(8.0),
        ),
        (
            "fixed",
            soup(
                22,
                300,
                Vec3::new(-3.0, 0.0, 0.0),
                Vec3::new(3.0, 0.2, 1.0),
                0.1,
            ),
            Resolution::Fixed(9),
        ),
        (
            "flat",
            soup(23, 200, Vec3::splat(-1.0), Vec3::splat(1.0), 0.2)
                .into_iter()
                .map(|t| t.map(|p| Vec3::new(p.x, p.y, -2.0)))
                .collect(),
            Resolution::default(),
        ),
        (
            "one",
            vec![[Vec3::ZERO, Vec3::X, Vec3::Y]],
            Resolution::default(),
        ),
    ];
    for (name, triangles, resolution) in scenes {
        let mut tracer = Tracer::new(
            gpu(),
            TracerOptions {
                resolution,
                ..Default::default()
            },
        )
        .unwrap();
        tracer.load_triangles(&triangles).unwrap();
        let stats = tracer.grid_stats().unwrap();
        let cells = tracer.grid().read_cells(gpu()).unwrap();
        let set = TriangleSet::new(&triangles, &vec![true; triangles.len()]).unwrap();
        let valid: Vec<bool> = (0..triangles.len() as u32)
            .map(|i| set.is_hittable(i))
            .collect();
        let (expected, candidates) = cpu::bin_triangles(&stats.info, &triangles, &valid);
        assert_eq!(
            u64::from(stats.candidates),
            candidates,
            "{name}: candidates"
        );
        assert_eq!(cells, expected, "{name}: cells");
        assert_eq!(
            u64::from(stats.pairs),
            expected.iter().map(|c| c.len() as u64).sum::<u64>(),
            "{name}: pairs"
        );
        let (lo, hi) = triangles
            .iter()
            .flatten()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        let n = triangles.len() as u32;
        let (target, max_cells, fixed) = match resolution {
            Resolution::Density(l) => {
                let c = ((l as f64) * n as f64).ceil() as u32;
                (c, c, 0)
            }
            Resolution::Fixed(k) => (k * k * k, k * k * k, k),
        };
        let mirror = cpu::resolve(
            (lo, hi),
            &UniformGridParams {
                triangle_count: n,
                target_cells: target,
                max_cells,
                fixed_resolution: fixed,
                max_axis_cells: MAX_AXIS_CELLS,
                ..Default::default()
            },
        );
        assert_eq!(stats.info.origin, mirror.origin, "{name}");
        for a in 0..3 {
            assert!(
                stats.info.dims[a].abs_diff(mirror.dims[a]) <= 1,
                "{name}: {:?} vs {:?}",
                stats.info.dims,
                mirror.dims
            );
        }
        assert!(stats.info.cell_count <= max_cells.max(1), "{name}");
    }
}

fn temp_dir(name: &str) -> ScratchDir {
    ScratchDir::new(&format!("trace-{name}"))
}

fn ray_bytes(rays: &[Ray]) -> Vec<u8> {
    rays.iter()
        .flat_map(|r| bytemuck::bytes_of(r).to_vec())
        .collect()
}

fn run_trace(args: &[&std::ffi::OsStr]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_gridrt"))
        .arg("trace")
        .args(args)
        .output()
        .unwrap()
}

/// `gridrt trace` writes the documented records, hit by hit the CPU BVH's over the scene's
/// triangles (ids as in the AOVs), for both tracers and --any-hit.
#[test]
fn trace_command_writes_hits_of_the_scene() {
    let scene_path = format!("{}/assets/obj/shapes.obj", env!("CARGO_MANIFEST_DIR"));
    let scene = gridrt::scene::Scene::load(&scene_path).unwrap();
    let triangles = scene.world_triangles(0.0);
    let (lo, hi) = triangles
        .iter()
        .flatten()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let rays = rays_for(30, &triangles, lo, hi, 300);
    let dir = temp_dir("good");
    let rays_path = dir.join("rays.bin");
    std::fs::write(&rays_path, ray_bytes(&rays)).unwrap();
    let (closest, any) = reference_hits(&triangles, &rays);
    for secondary in ["ivw", "ec"] {
        let out = dir.join(format!("hits_{secondary}.bin"));
        let output = run_trace(&[
            scene_path.as_ref(),
            "--rays".as_ref(),
            rays_path.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--secondary".as_ref(),
            secondary.as_ref(),
        ]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let bytes = std::fs::read(&out).unwrap();
        assert_eq!(bytes.len(), 16 * rays.len());
        for (i, record) in bytes.chunks_exact(16).enumerate() {
            let word = |k: usize| u32::from_le_bytes(record[4 * k..4 * k + 4].try_into().unwrap());
            let hit = RayHit {
                t: f32::from_bits(word(0)),
                triangle: word(1),
                u: f32::from_bits(word(2)),
                v: f32::from_bits(word(3)),
            };
            assert!(
                agrees(&triangles, &rays[i], &hit, &closest[i]),
                "{secondary} ray {i}: {hit:?} vs {:?}",
                closest[i]
            );
            if !hit.is_hit() {
                assert_eq!(hit.t, f32::INFINITY);
            }
        }
        let out = dir.join("any.bin");
        let output = run_trace(&[
            scene_path.as_ref(),
            "--rays".as_ref(),
            rays_path.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--any-hit".as_ref(),
            "--secondary".as_ref(),
            secondary.as_ref(),
        ]);
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let flags: Vec<u32> = std::fs::read(&out)
            .unwrap()
            .chunks_exact(4)
            .map(|b| u32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        let mismatches = flags
            .iter()
            .zip(&any)
            .filter(|(&g, &c)| g != u32::from(c))
            .count();
        assert_eq!(mismatches, 0, "{secondary} any-hit flags");
    }
}

/// Bad RAYS files are refused with the file and the first bad ray named.
#[test]
fn trace_command_names_the_first_bad_ray() {
    let dir = temp_dir("bad");
    let good = Ray {
        origin: [0.0, 0.0, 5.0],
        t_min: 0.0,
        direction: [0.0, 0.0, -1.0],
        t_max: f32::INFINITY,
    };
    let mut nan = good;
    nan.direction[1] = f32::NAN;
    let zero = Ray {
        direction: [0.0; 3],
        ..good
    };
    // Found by tests/fuzz_frames.rs: the GPU hit along a direction of 1e-39 what the CPU
    // BVH missed; GPUs may flush such directions to zero.
    let subnormal = Ray {
        direction: [7e-39, -3e-39, 0.0],
        ..good
    };
    let mut short = ray_bytes(&[good, good]);
    short.truncate(40);
    let cases: [(&str, Vec<u8>, &str); 4] = [
        (
            "short.bin",
            short,
            "not a whole number of 32-byte rays (ray 1 is cut short)",
        ),
        (
            "nan.bin",
            ray_bytes(&[good, good, nan]),
            "ray 2: direction.y is NaN",
        ),
        (
            "zero.bin",
            ray_bytes(&[zero, nan]),
            "ray 0: the direction is zero",
        ),
        (
            "subnormal.bin",
            ray_bytes(&[good, subnormal]),
            "ray 1: the direction is subnormal (every component below 1.1754944e-38",
        ),
    ];
    for (name, bytes, expected) in cases {
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        let output = run_trace(&[
            "--rays".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            dir.join("hits.bin").as_os_str(),
        ]);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{name}");
        assert!(
            stderr.contains(name) && stderr.contains(expected),
            "{name}: {stderr}"
        );
    }
}

/// Extended: IVW and EC against the BVH on the shared scenes (long thin triangles in
/// Sibenik, closed spheres in the Cornell box). Run with
/// `cargo test --release --test uniform_grid -- --ignored`; skipped when
/// `../shared/scenes` is absent.
#[test]
#[ignore]
fn shared_scene_hits_match_the_bvh() {
    let root = ["/../shared/scenes", "/../../shared/scenes"]
        .map(|rel| format!("{}{rel}", env!("CARGO_MANIFEST_DIR")))
        .into_iter()
        .find(|p| std::path::Path::new(p).is_dir());
    let Some(root) = root else {
        eprintln!("skipping: ../shared/scenes is absent");
        return;
    };
    for name in ["cornell/CornellBox-Sphere.obj", "sibenik/sibenik.obj"] {
        let scene = gridrt::scene::Scene::load(format!("{root}/{name}")).unwrap();
        let triangles = scene.world_triangles(0.0);
        let (lo, hi) = triangles
            .iter()
            .flatten()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        let rays = rays_for(40, &triangles, lo, hi, 3000);
        check_tracers(name, &triangles, &rays, TracerOptions::default());
    }
}

/// No triangles (or none hittable): every ray misses, through both tracers.
#[test]
fn empty_and_degenerate_scenes_miss_everything() {
    let degenerate = vec![[Vec3::ZERO, Vec3::X, Vec3::X * 2.0]];
    for triangles in [Vec::new(), degenerate] {
        let rays = rays_for(
            50,
            &[[Vec3::ZERO, Vec3::X, Vec3::Y]],
            Vec3::ZERO,
            Vec3::ONE,
            64,
        );
        for secondary in [Secondary::Ivw, Secondary::Ec] {
            let mut tracer = Tracer::new(
                gpu(),
                TracerOptions {
                    secondary,
                    ..Default::default()
                },
            )
            .unwrap();
            tracer.load_triangles(&triangles).unwrap();
            let hits = tracer.closest_hits(&rays).unwrap();
            assert!(
                hits.iter().all(|h| *h == RayHit::MISS),
                "{secondary:?} {triangles:?}"
            );
        }
    }
}

/// Rays lying in cell planes, along cell edges (two coordinates on planes, axis-parallel) and
/// through cell corners, placed from the grid the GPU resolved.
#[test]
fn rays_on_cell_planes_edges_and_corners() {
    let (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
    let triangles = soup(60, 800, lo, hi, 0.2);
    let mut probe = Tracer::new(gpu(), TracerOptions::default()).unwrap();
    probe.load_triangles(&triangles).unwrap();
    let info = probe.grid_stats().unwrap().info;
    let plane = |axis: usize, k: u32| info.origin[axis] + k as f32 * info.cell_size[axis];
    let mut r = rng(61);
    let mut rays = Vec::new();
    for i in 0..600 {
        let k = |r: &mut rand::rngs::StdRng, axis: usize| r.random_range(0..=info.dims[axis]);
        let mut o = random_point(&mut r, lo, hi);
        let mut d = Vec3::new(
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
            r.random_range(-1.0..1.0),
        );
        let a = i % 3;
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        match i % 3 {
            // In the plane of a cell face.
            0 => {
                o[a] = plane(a, k(&mut r, a));
                d[a] = 0.0;
            }
            // Along a cell edge.
            1 => {
                o[b] = plane(b, k(&mut r, b));
                o[c] = plane(c, k(&mut r, c));
                d = Vec3::ZERO;
                d[a] = if r.random_bool(0.5) { 1.0 } else { -1.0 };
                o[a] = if d[a] > 0.0 { -3.0 } else { 3.0 };
            }
            // Through a cell corner, from outside.
            _ => {
                let corner = Vec3::new(
                    plane(0, k(&mut r, 0)),
                    plane(1, k(&mut r, 1)),
                    plane(2, k(&mut r, 2)),
                );
                o = corner + d.normalize_or(Vec3::X) * 4.0;
                d = corner - o;
            }
        }
        if d == Vec3::ZERO {
            d = Vec3::X;
        }
        rays.push(Ray {
            origin: o.to_array(),
            t_min: 0.0,
            direction: d.to_array(),
            t_max: f32::INFINITY,
        });
    }
    check_tracers("cell planes", &triangles, &rays, TracerOptions::default());
}

const GARBAGE: u32 = 0xdead_beef;

/// 300 rays into a 600-triangle soup, the Tracer that holds the soup, and the rays' CPU BVH
/// hits: the fixture of the GPU-counted batch tests.
struct CountedBatch<'g> {
    triangles: Vec<[Vec3; 3]>,
    rays: Vec<Ray>,
    closest: Vec<RayHit>,
    tracer: Tracer<'g>,
    ray_buffer: wgpu::Buffer,
}

impl CountedBatch<'static> {
    fn new(seed: u64) -> Self {
        let gpu = gpu();
        let (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
        let triangles = soup(seed, 600, lo, hi, 0.2);
        let rays = rays_for(seed + 1, &triangles, lo, hi, 300);
        let (closest, _) = reference_hits(&triangles, &rays);
        let mut tracer = Tracer::new(gpu, TracerOptions::default()).unwrap();
        tracer.load_triangles(&triangles).unwrap();
        let ray_buffer = gpu
            .upload("rays", &rays, wgpu::BufferUsages::empty())
            .unwrap();
        Self {
            triangles,
            rays,
            closest,
            tracer,
            ray_buffer,
        }
    }

    /// Records `record` over a batch of `counted` rays, the count written by an earlier "pass"
    /// (a copy in the same commands), into a garbage-filled hit buffer, and checks that exactly
    /// the first `min(counted, capacity)` rays were traced, as the CPU BVH traces them.
    fn check(
        &self,
        counted: u32,
        capacity: u32,
        prepare: impl FnOnce(&mut wgpu::CommandEncoder),
        record: impl FnOnce(&mut wgpu::ComputePass<'_>, RayBatch<'_>, &wgpu::Buffer),
    ) {
        let gpu = gpu();
        let none = wgpu::BufferUsages::empty();
        let hits = gpu
            .upload("hits", &vec![GARBAGE; 4 * self.rays.len()], none)
            .unwrap();
        let source = gpu.upload("count source", &[counted], none).unwrap();
        let count = gpu.storage_buffer("count", 4, none).unwrap();
        let mut encoder = gpu.encoder("batch");
        prepare(&mut encoder);
        encoder.copy_buffer_to_buffer(&source, 0, &count, 0, 4);
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            let batch = RayBatch {
                rays: &self.ray_buffer,
                ray_count: &count,
            };
            record(&mut pass, batch, &hits);
        }
        gpu.submit_and_wait(encoder).unwrap();
        let got = gpu.read_buffer::<RayHit>(&hits, self.rays.len()).unwrap();
        let counted = counted.min(capacity) as usize;
        for (i, (g, c)) in got[..counted].iter().zip(&self.closest).enumerate() {
            assert!(
                agrees(&self.triangles, &self.rays[i], g, c),
                "ray {i}: GPU {g:?}, BVH {c:?}"
            );
        }
        let untouched: RayHit = bytemuck::cast([GARBAGE; 4]);
        assert!(
            got[counted..].iter().all(|h| *h == untouched),
            "{counted} counted"
        );
    }

    /// Runs `record` (a tracer of capacity 10) over all 300 rays and returns its error.
    fn refused(
        &self,
        record: impl FnOnce(
            &mut wgpu::ComputePass<'_>,
            RayBatch<'_>,
            &wgpu::Buffer,
        ) -> gridrt::GpuResult<()>,
    ) -> String {
        let gpu = gpu();
        let none = wgpu::BufferUsages::empty();
        let count = gpu.upload("count", &[5u32], none).unwrap();
        let hits = gpu.storage_buffer("hits", 16 * 300, none).unwrap();
        let mut encoder = gpu.encoder("too many");
        let mut pass = encoder.begin_compute_pass(&Default::default());
        let batch = RayBatch {
            rays: &self.ray_buffer,
            ray_count: &count,
        };
        record(&mut pass, batch, &hits).unwrap_err().to_string()
    }
}

/// IVW over a batch whose count an earlier pass wrote on the GPU (as the renderer's stages
/// do): exactly the counted rays are traced, the rest of the hit buffer keeps its garbage,
/// and a ray buffer larger than the tracer's capacity is refused.
#[test]
fn ivw_batch_counted_on_the_gpu_traces_only_the_counted_rays() {
    use gridrt::internals::uniform_grid::ivw::{TraceQuery, DEFAULT_STEP_BUDGET};
    use gridrt::internals::uniform_grid::IvwTracer;
    let gpu = gpu();
    let fixture = CountedBatch::new(70);
    let capacity = fixture.rays.len() as u32;
    let ivw = IvwTracer::new(gpu, capacity, DEFAULT_STEP_BUDGET).unwrap();
    let (grid, setup) = (fixture.tracer.grid(), fixture.tracer.setup());
    let rounds = 64;
    for counted in [0u32, 1, 257, capacity] {
        let record =
            |pass: &mut wgpu::ComputePass<'_>, batch: RayBatch<'_>, hits: &wgpu::Buffer| {
                ivw.record_batch(
                    gpu,
                    pass,
                    grid,
                    setup,
                    batch,
                    hits,
                    TraceQuery::default(),
                    rounds,
                )
                .unwrap()
            };
        fixture.check(counted, capacity, |_| {}, record);
        assert_eq!(
            gpu.read_buffer::<u32>(ivw.remaining(rounds), 1).unwrap(),
            [0]
        );
    }
    let small = IvwTracer::new(gpu, 10, DEFAULT_STEP_BUDGET).unwrap();
    let refused = fixture.refused(|pass, batch, hits| {
        small.record_batch(
            gpu,
            pass,
            grid,
            setup,
            batch,
            hits,
            TraceQuery::default(),
            1,
        )
    });
    assert!(refused.contains("300 rays"), "{refused}");
}

/// EC over a batch whose count an earlier pass wrote on the GPU (the renderer's bounces):
/// exactly the counted rays are traced, the rest of the hit buffer keeps its garbage, a
/// count above the capacity is clamped to it, and a ray buffer larger than the tracer's
/// capacity is refused.
#[test]
fn ec_batch_counted_on_the_gpu_traces_only_the_counted_rays() {
    use gridrt::internals::uniform_grid::ivw::TraceQuery;
    use gridrt::internals::uniform_grid::EcTracer;
    let gpu = gpu();
    let fixture = CountedBatch::new(72);
    let capacity = fixture.rays.len() as u32;
    let (grid, setup) = (fixture.tracer.grid(), fixture.tracer.setup());
    let ec = EcTracer::new(gpu, grid, capacity, capacity * 64).unwrap();
    // The same tracer after a batch of all the rays, then fewer: nothing of the earlier
    // batch's count remains.
    for counted in [capacity, 0, 1, 257, u32::MAX] {
        let clear = |encoder: &mut wgpu::CommandEncoder| {
            encoder.clear_buffer(ec.overflow_buffer(), 0, None)
        };
        let record =
            |pass: &mut wgpu::ComputePass<'_>, batch: RayBatch<'_>, hits: &wgpu::Buffer| {
                ec.record_batch(gpu, pass, grid, setup, batch, hits, TraceQuery::default())
                    .unwrap()
            };
        fixture.check(counted, capacity, clear, record);
        assert_eq!(
            gpu.read_buffer::<u32>(ec.overflow_buffer(), 1).unwrap(),
            [0]
        );
    }
    let small = EcTracer::new(gpu, grid, 10, 640).unwrap();
    let refused = fixture.refused(|pass, batch, hits| {
        small.record_batch(gpu, pass, grid, setup, batch, hits, TraceQuery::default())
    });
    assert!(refused.contains("300 rays"), "{refused}");
}
