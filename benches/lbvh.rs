//! `cargo bench --bench lbvh`: the GPU LBVH build against the camera-grid build on the same
//! triangles (the dragon at 11k, 48k and 203k from `../shared/scenes/dragon`, skipped with a
//! note when absent, and a procedural field of spheres), with the log-log slope of build time
//! against triangle count over the dragons; beside it, a closest-hit trace of the image's
//! primary rays through each. GPU times come from timestamp queries where the adapter has
//! them, else from the wall clock around each submission; medians of `GRIDRT_BENCH_SAMPLES`
//! (default 5) after one warm-up. `GRIDRT_BENCH_SIZE` sets the square image (default 1024),
//! `GRIDRT_SCENES` the scene folder (default `../shared/scenes`, for a git worktree elsewhere).

mod common;

use std::time::Instant;

use common::report::log_log_slope;
use common::{load_obj, scenes_root, sphere_field};
use glam::Vec3;
use gridrt::internals::camera_grid::{
    GpuCameraGrid, GpuGridConfig, GpuProjection, GpuTriangles, PinholeProjection, Projection,
};
use gridrt::internals::lbvh::{LbvhBuild, LbvhStage, LbvhTracer};
use gridrt::internals::reference::{CullMode, TriangleSet};
use gridrt::internals::timing::PassTimer;
use gridrt::internals::uniform_grid::Ray;
use gridrt::internals::uniform_grid::RayBatch;
use gridrt::Gpu;

const NEAR_CLIP: f32 = 1e-3;

/// (name, triangles, whether it is a dragon).
fn scenes() -> Vec<(String, Vec<[Vec3; 3]>, bool)> {
    let root = scenes_root().join("dragon");
    let mut scenes = Vec::new();
    for size in ["11k", "48k", "203k"] {
        let path = root.join(format!("dragon_{size}.obj"));
        match load_obj(&path) {
            Some(tris) => scenes.push((format!("dragon {size}"), tris, true)),
            None => println!("skipping dragon {size}: {} not found", path.display()),
        }
    }
    scenes.push(("sphere field 82k".into(), sphere_field(), false));
    scenes
}

/// The median GPU seconds of `record`'s pass over `samples` submissions after a warm-up.
fn time_pass(
    gpu: &Gpu,
    timer: &mut PassTimer,
    samples: usize,
    mut record: impl FnMut(&mut wgpu::ComputePass<'_>),
) -> f64 {
    let mut times = Vec::new();
    for _ in 0..=samples {
        let mut encoder = gpu.encoder("bench");
        {
            let mut pass = timer.begin_pass(&mut encoder, "pass").unwrap();
            record(&mut pass);
        }
        timer.resolve(&mut encoder);
        let start = Instant::now();
        gpu.submit_and_wait(encoder).unwrap();
        let wall = start.elapsed().as_secs_f64();
        times.push(match timer.read(gpu).unwrap() {
            Some(p) => p[0].1 * 1e-3,
            None => wall,
        });
    }
    let mut times = times.split_off(1);
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Median GPU seconds of each build stage: one submission per sample with the stages in
/// consecutive timed passes (or, without timestamps, one submission per stage).
fn time_stages(gpu: &Gpu, samples: usize, bvh: &LbvhBuild, triangles: &GpuTriangles) -> [f64; 4] {
    let mut timer = PassTimer::new(gpu, LbvhStage::ALL.len() as u32);
    let mut times: Vec<[f64; 4]> = Vec::new();
    for _ in 0..=samples {
        let mut sample = [0.0; 4];
        if timer.is_gpu_timed() {
            let mut encoder = gpu.encoder("stages");
            for stage in LbvhStage::ALL {
                let mut pass = timer.begin_pass(&mut encoder, stage.name()).unwrap();
                bvh.record_stage(gpu, &mut pass, triangles.inputs(), stage)
                    .unwrap();
            }
            timer.resolve(&mut encoder);
            gpu.submit_and_wait(encoder).unwrap();
            let passes = timer.read(gpu).unwrap().expect("GPU-timed");
            for (k, (_, ms)) in passes.iter().enumerate() {
                sample[k] = ms * 1e-3;
            }
        } else {
            for (k, stage) in LbvhStage::ALL.into_iter().enumerate() {
                let mut encoder = gpu.encoder("stage");
                {
                    let mut pass = encoder.begin_compute_pass(&Default::default());
                    bvh.record_stage(gpu, &mut pass, triangles.inputs(), stage)
                        .unwrap();
                }
                let start = Instant::now();
                gpu.submit_and_wait(encoder).unwrap();
                sample[k] = start.elapsed().as_secs_f64();
            }
        }
        times.push(sample);
    }
    let times = &times[1..];
    std::array::from_fn(|k| {
        let mut column: Vec<f64> = times.iter().map(|t| t[k]).collect();
        column.sort_by(f64::total_cmp);
        column[column.len() / 2]
    })
}

struct Row {
    name: String,
    triangles: usize,
    dragon: bool,
    grid_build: f64,
    lbvh_build: f64,
    /// Per stage of [`LbvhStage::ALL`].
    lbvh_stages: [f64; 4],
    grid_trace: f64,
    lbvh_trace: f64,
    hits: usize,
}

fn main() {
    let gpu = Gpu::new().expect("a GPU adapter");
    let env = |name: &str, default: usize| {
        std::env::var(name)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    };
    let size = env("GRIDRT_BENCH_SIZE", 1024) as u32;
    let samples = env("GRIDRT_BENCH_SAMPLES", 5).max(1);
    let mut timer = PassTimer::new(&gpu, 1);
    let mut rows = Vec::new();
    for (name, tris, dragon) in scenes() {
        let set = TriangleSet::new(&tris, &vec![false; tris.len()]).expect("one flag each");
        let triangles = GpuTriangles::upload(&gpu, &set).unwrap();
        let (lo, hi) = tris.iter().flatten().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let (centre, extent) = ((lo + hi) * 0.5, hi - lo);
        let eye = centre + Vec3::new(0.3, 0.25, 1.0).normalize() * extent.length() * 1.1;
        let camera =
            PinholeProjection::look_at(eye, centre, Vec3::Y, 50f32.to_radians(), size, size)
                .expect("valid camera");

        let config = GpuGridConfig::new(size, size, NEAR_CLIP, set.len() as u32);
        let mut grid = GpuCameraGrid::new(&gpu, config).unwrap();
        grid.set_projection(&gpu, &GpuProjection::from(camera))
            .unwrap();
        loop {
            let mut encoder = gpu.encoder("grid");
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                grid.record_build(&gpu, &mut pass, triangles.inputs())
                    .unwrap();
            }
            gpu.submit_and_wait(encoder).unwrap();
            if !grid.grow_if_overflowed(&gpu).unwrap() {
                break;
            }
        }
        let grid_build = time_pass(&gpu, &mut timer, samples, |pass| {
            grid.record_build(&gpu, pass, triangles.inputs()).unwrap()
        });
        let grid_trace = time_pass(&gpu, &mut timer, samples, |pass| {
            grid.record_trace(&gpu, pass, triangles.inputs()).unwrap()
        });

        let bvh = LbvhBuild::new(&gpu, set.len() as u32).unwrap();
        let lbvh_build = time_pass(&gpu, &mut timer, samples, |pass| {
            bvh.record(&gpu, pass, triangles.inputs()).unwrap()
        });
        let lbvh_stages = time_stages(&gpu, samples, &bvh, &triangles);
        let rays: Vec<Ray> = (0..size * size)
            .map(|i| Ray {
                origin: eye.to_array(),
                t_min: 0.0,
                direction: camera.pixel_ray(i % size, i / size).to_array(),
                t_max: f32::INFINITY,
            })
            .collect();
        let none = wgpu::BufferUsages::empty();
        let ray_buffer = gpu.upload("rays", &rays, none).unwrap();
        let count = gpu.upload("ray count", &[rays.len() as u32], none).unwrap();
        let batch = RayBatch {
            rays: &ray_buffer,
            ray_count: &count,
        };
        let mut tracer = LbvhTracer::new(&gpu, rays.len() as u32).unwrap();
        let cull = CullMode::SingleSidedBackFaces;
        let lbvh_trace = time_pass(&gpu, &mut timer, samples, |pass| {
            tracer
                .record_closest_hit(&gpu, pass, &bvh, triangles.inputs(), batch, cull)
                .unwrap()
        });
        let hits = tracer
            .read_hits(&gpu, rays.len())
            .unwrap()
            .iter()
            .filter(|h| h.is_hit())
            .count();
        println!(
            "{name}: grid build {:.2} ms, lbvh build {:.2} ms, grid trace {:.2} ms, lbvh trace {:.2} ms",
            grid_build * 1e3,
            lbvh_build * 1e3,
            grid_trace * 1e3,
            lbvh_trace * 1e3
        );
        rows.push(Row {
            name,
            triangles: set.len(),
            dragon,
            grid_build,
            lbvh_build,
            lbvh_stages,
            grid_trace,
            lbvh_trace,
            hits,
        });
    }
    println!(
        "\n{}, {} timing, {size}x{size} primary rays, median of {samples}:\n",
        gpu.describe(),
        if timer.is_gpu_timed() {
            "timestamp"
        } else {
            "wall-clock"
        }
    );
    println!("| scene | triangles | camera grid build ms | LBVH build ms | LBVH / grid build | camera grid trace ms | LBVH trace ms | LBVH / grid trace | hit pixels |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
            r.name,
            r.triangles,
            r.grid_build * 1e3,
            r.lbvh_build * 1e3,
            r.lbvh_build / r.grid_build,
            r.grid_trace * 1e3,
            r.lbvh_trace * 1e3,
            r.lbvh_trace / r.grid_trace,
            r.hits
        );
    }
    println!(
        "\nLBVH build by stage (ms, one submission per sample, stages in consecutive passes):\n"
    );
    let names: Vec<&str> = LbvhStage::ALL.iter().map(|s| s.name()).collect();
    println!("| scene | {} | sum |", names.join(" | "));
    println!("|---|{}---:|", "---:|".repeat(names.len()));
    for r in &rows {
        let cells: Vec<String> = r
            .lbvh_stages
            .iter()
            .map(|t| format!("{:.2}", t * 1e3))
            .collect();
        println!(
            "| {} | {} | {:.2} |",
            r.name,
            cells.join(" | "),
            r.lbvh_stages.iter().sum::<f64>() * 1e3
        );
    }
    let dragons: Vec<&Row> = rows.iter().filter(|r| r.dragon).collect();
    if dragons.len() >= 2 {
        let slope = |f: fn(&Row) -> f64| {
            log_log_slope(
                &dragons
                    .iter()
                    .map(|r| (r.triangles as f64, f(r)))
                    .collect::<Vec<_>>(),
            )
            .unwrap_or(f64::NAN)
        };
        println!(
            "\nlog-log slope of build time against triangles over the dragons: camera grid {:.2}, LBVH {:.2}",
            slope(|r| r.grid_build),
            slope(|r| r.lbvh_build)
        );
    }
}
