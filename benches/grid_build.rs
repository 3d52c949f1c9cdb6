//! `cargo bench --bench grid_build`: the camera-grid build alone (bin, count, scan, emit,
//! counting sort, work items; no trace), GPU timestamps of one pass per build, with the
//! default grid (`GpuGridConfig::new`) and the `primary` bench's views: bunny, the dragon at
//! 11k, 48k and 203k triangles, Sibenik from inside the nave, and the built-in scene
//! mid-animation. Builds are taken in rounds over the scenes, so a change of machine load
//! reaches every scene alike. Prints a table with the median and fastest build and the
//! log-log slope of the dragon's build time against its triangle count.
//! `GRIDRT_BENCH_SIZES=1024` (default), `GRIDRT_BENCH_BUILDS=15` (timed builds per scene),
//! `GRIDRT_BENCH_SCENES=builtin,bunny,dragon11k,dragon48k,dragon,sibenik` (default all),
//! `GRIDRT_SCENES=DIR` the scene folder (default `../shared/scenes`; scenes there are
//! skipped with a note when it is absent).

mod common;

use common::report::{log_log_slope, median, Table};
use common::views::{builtin_mid_animation, Scene, View};
use common::{load_obj, scenes_root};
use gridrt::internals::camera_grid::{GpuCameraGrid, GpuGridConfig, GpuTriangles};
use gridrt::internals::reference::TriangleSet;
use gridrt::internals::timing::PassTimer;
use gridrt::Gpu;

const NEAR_CLIP: f32 = 1e-3;

fn list(var: &str, default: &str) -> Vec<String> {
    std::env::var(var)
        .unwrap_or_else(|_| default.to_string())
        .split(',')
        .map(|s| s.trim().to_string())
        .collect()
}

fn scenes() -> Vec<Scene> {
    let wanted = list(
        "GRIDRT_BENCH_SCENES",
        "builtin,bunny,dragon11k,dragon48k,dragon,sibenik",
    );
    let mut scenes = Vec::new();
    if wanted.iter().any(|w| w == "builtin") {
        scenes.push(builtin_mid_animation());
    }
    // (name, file, eye inside): the `primary` bench's views.
    for (name, file, inside) in [
        ("bunny", "bunny/bunny.obj", false),
        ("dragon11k", "dragon/dragon_11k.obj", false),
        ("dragon48k", "dragon/dragon_48k.obj", false),
        ("dragon", "dragon/dragon_203k.obj", false),
        ("sibenik", "sibenik/sibenik.obj", true),
    ] {
        if !wanted.iter().any(|w| w == name) {
            continue;
        }
        let path = scenes_root().join(file);
        let Some(tris) = load_obj(&path) else {
            println!(
                "skipping {name}: {} not found or unreadable",
                path.display()
            );
            continue;
        };
        let prefix = if name.starts_with("dragon") {
            "dragon"
        } else {
            name
        };
        scenes.push(Scene {
            name: format!("{prefix} {}k", tris.len() / 1000),
            set: TriangleSet::new(&tris, &vec![true; tris.len()]).expect("one flag per triangle"),
            view: View::of_model(&tris, inside, 1.1),
        });
    }
    scenes
}

/// One build's GPU milliseconds.
fn time_build(
    gpu: &Gpu,
    timer: &mut PassTimer,
    grid: &mut GpuCameraGrid,
    triangles: &GpuTriangles,
) -> f64 {
    let mut encoder = gpu.encoder("grid build");
    {
        let mut pass = timer.begin_pass(&mut encoder, "build").unwrap();
        grid.record_build(gpu, &mut pass, triangles.inputs())
            .unwrap();
    }
    timer.resolve(&mut encoder);
    gpu.submit_and_wait(encoder).unwrap();
    timer.read(gpu).unwrap().expect("GPU-timed")[0].1
}

fn main() {
    // `cargo bench` passes `--bench`; a filter is not supported.
    let gpu = Gpu::new().expect("a GPU adapter");
    println!("adapter: {}", gpu.describe());
    let mut timer = PassTimer::new(&gpu, 1);
    if !timer.is_gpu_timed() {
        println!("skipping: the adapter has no timestamp queries");
        return;
    }
    let sizes: Vec<u32> = list("GRIDRT_BENCH_SIZES", "1024")
        .iter()
        .map(|s| s.parse().expect("sizes are integers"))
        .collect();
    let builds: usize = std::env::var("GRIDRT_BENCH_BUILDS")
        .map(|s| s.parse().expect("GRIDRT_BENCH_BUILDS is an integer"))
        .unwrap_or(15);
    let scenes = scenes();
    for size in sizes {
        let mut grids: Vec<(GpuCameraGrid, GpuTriangles, Vec<f64>)> = scenes
            .iter()
            .map(|scene| {
                let triangles = GpuTriangles::upload(&gpu, &scene.set).unwrap();
                let config = GpuGridConfig::new(size, size, NEAR_CLIP, scene.set.len() as u32);
                let mut grid = GpuCameraGrid::new(&gpu, config).unwrap();
                grid.set_projection(&gpu, &scene.view.projection(size))
                    .unwrap();
                // Grow until the frame fits, then warm up.
                loop {
                    time_build(&gpu, &mut timer, &mut grid, &triangles);
                    if !grid.grow_if_overflowed(&gpu).unwrap() {
                        break;
                    }
                }
                time_build(&gpu, &mut timer, &mut grid, &triangles);
                (grid, triangles, Vec::new())
            })
            .collect();
        for _ in 0..builds {
            for (grid, triangles, samples) in &mut grids {
                samples.push(time_build(&gpu, &mut timer, grid, triangles));
            }
        }
        let mut table = Table::new(&[
            "scene",
            "triangles",
            "size",
            "pairs",
            "build ms (median)",
            "build ms (fastest)",
        ]);
        let mut dragon = Vec::new();
        for (scene, (grid, _, samples)) in scenes.iter().zip(&grids) {
            let stats = grid.read_stats(&gpu).unwrap();
            let fastest = samples.iter().copied().fold(f64::INFINITY, f64::min);
            let build = median(samples.clone());
            if scene.name.starts_with("dragon") {
                dragon.push((scene.set.len() as f64, build));
            }
            table.row(vec![
                scene.name.clone(),
                scene.set.len().to_string(),
                size.to_string(),
                stats.pairs.to_string(),
                format!("{build:.2}"),
                format!("{fastest:.2}"),
            ]);
        }
        print!("{}", table.to_markdown());
        if let Some(slope) = log_log_slope(&dragon) {
            println!("dragon build time against triangles, log-log slope: {slope:.2}");
        }
    }
}
