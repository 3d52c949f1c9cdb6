//! `cargo bench --bench uniform`: the uniform grid's build and the two secondary-ray tracers
//! on reflection-like rays (origins on random triangles, directions uniform on the sphere,
//! t_min a 1e-5 of the scene diagonal) over the shared scenes (`../shared/scenes`; skipped
//! with a note when absent), for several densities lambda and the paper's fixed 128^3.
//! Times are wall clock around each call on a warm tracer (median of 3), uploads and
//! readbacks included, the same for IVW and EC. `GRIDRT_BENCH_RAYS` sets the ray count
//! (default 20000).

use std::time::Instant;

use glam::Vec3;
use gridrt::internals::uniform_grid::{Ray, Resolution};
use gridrt::scene::Scene;
use gridrt::trace::{Secondary, Tracer, TracerOptions};
use rand::{Rng, SeedableRng};

fn reflection_rays(triangles: &[[Vec3; 3]], count: usize) -> Vec<Ray> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let (lo, hi) = triangles
        .iter()
        .flatten()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let t_min = (hi - lo).length() * 1e-5;
    (0..count)
        .map(|_| {
            let [a, b, c] = triangles[rng.random_range(0..triangles.len())];
            let (mut u, mut v): (f32, f32) = (rng.random(), rng.random());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let d = loop {
                let d = Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                if d.length_squared() <= 1.0 && d.length_squared() > 1e-6 {
                    break d;
                }
            };
            Ray {
                origin: (a + (b - a) * u + (c - a) * v).to_array(),
                t_min,
                direction: d.to_array(),
                t_max: f32::INFINITY,
            }
        })
        .collect()
}

fn median_ms(mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..3)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[1]
}

fn main() {
    // Beside the checkout; a worktree under wt/ looks one level further up.
    let root = ["/../shared/scenes", "/../../shared/scenes"]
        .map(|rel| format!("{}{rel}", env!("CARGO_MANIFEST_DIR")))
        .into_iter()
        .find(|p| std::path::Path::new(p).is_dir())
        .unwrap_or_else(|| format!("{}/../shared/scenes", env!("CARGO_MANIFEST_DIR")));
    let scenes = [
        "dragon/dragon_48k.obj",
        "sibenik/sibenik.obj",
        "bunny/bunny.obj",
    ];
    let ray_count: usize = std::env::var("GRIDRT_BENCH_RAYS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20000);
    let gpu = gridrt::Gpu::new().expect("a GPU adapter");
    println!("adapter: {}", gpu.describe());
    println!("| scene | triangles | grid | dims | pairs (candidates) | build ms | IVW ms | EC ms | EC / IVW | (cell, ray) pairs per ray |");
    println!("|---|---:|---|---|---:|---:|---:|---:|---:|---:|");
    for name in scenes {
        let path = format!("{root}/{name}");
        let Ok(scene) = Scene::load(&path) else {
            println!("skipping {path}: not found (the shared scenes live in ../shared/scenes)");
            continue;
        };
        let triangles = scene.world_triangles(0.0);
        let rays = reflection_rays(&triangles, ray_count);
        for resolution in [
            Resolution::Density(0.5),
            Resolution::Density(1.0),
            Resolution::Density(2.0),
            Resolution::Density(4.0),
            Resolution::Density(8.0),
            Resolution::Fixed(128),
        ] {
            let mut ms = Vec::new();
            let mut stats = None;
            let mut ec_pairs = 0;
            for secondary in [Secondary::Ivw, Secondary::Ec] {
                let options = TracerOptions {
                    resolution,
                    secondary,
                    ..Default::default()
                };
                let mut tracer = Tracer::new(&gpu, options).expect("tracer");
                tracer.load_scene(&scene, 0.0).expect("load");
                let build = median_ms(|| tracer.load_scene(&scene, 0.0).expect("load"));
                tracer.closest_hits(&rays).expect("warm-up trace");
                let trace = median_ms(|| {
                    tracer.closest_hits(&rays).expect("trace");
                });
                if secondary == Secondary::Ec {
                    ec_pairs = tracer.ec_pair_count().expect("pairs").unwrap_or(0);
                } else {
                    ms.push(build);
                }
                ms.push(trace);
                stats = Some(tracer.grid_stats().expect("stats"));
            }
            let stats = stats.expect("traced");
            let label = match resolution {
                Resolution::Density(l) => format!("lambda {l}"),
                Resolution::Fixed(n) => format!("fixed {n}^3"),
            };
            println!(
                "| {name} | {} | {label} | {:?} | {} ({}) | {:.0} | {:.0} | {:.0} | {:.2} | {:.1} |",
                triangles.len(),
                stats.info.dims,
                stats.pairs,
                stats.candidates,
                ms[0],
                ms[1],
                ms[2],
                ms[2] / ms[1],
                f64::from(ec_pairs) / rays.len() as f64
            );
        }
    }
}
