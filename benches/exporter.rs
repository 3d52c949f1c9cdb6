//! `cargo bench --bench exporter`: frames per second of writing an animation to PNG files,
//! the exporter's pipelined path (`export::export_frames`: frame N+1 submitted while frame N
//! reads back, files encoded on writer threads) against the one-frame-at-a-time path
//! (render, read everything back, encode, write, then the next frame) in the same run.
//! `GRIDRT_BENCH_FRAMES` (default 24) and `GRIDRT_BENCH_SIZE` (default 256) set the work.

use std::time::Instant;

use gridrt::export::{self, ExportOptions, FrameEvent, FrameRequest};
use gridrt::render::{RenderOptions, Renderer};
use gridrt::scene::Scene;
use gridrt::Gpu;

fn env_or(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .ok()
        .map(|v| v.parse().expect("a whole number"))
        .unwrap_or(default)
}

fn main() {
    let gpu = Gpu::new().expect("a GPU adapter");
    eprintln!("adapter: {}", gpu.describe());
    let frames = env_or("GRIDRT_BENCH_FRAMES", 24) as usize;
    let size = env_or("GRIDRT_BENCH_SIZE", 256);
    let scene = Scene::builtin();
    let dir = std::env::temp_dir().join(format!("gridrt-bench-exporter-{}", std::process::id()));
    let options = ExportOptions::new(dir.join("f_####.png").to_str().unwrap());
    let render_options = RenderOptions {
        width: size,
        height: size,
        ..Default::default()
    };
    let requests = || {
        (0..frames).map(|number| FrameRequest {
            number,
            time: scene.frame_time(number),
            camera: None,
        })
    };
    let mut renderer = Renderer::new(&gpu, render_options).expect("renderer");
    // Warm-up: shaders compiled, buffers grown.
    renderer.render(&scene, 0.0).expect("frame");

    let one_at_a_time = |renderer: &mut Renderer<'_>| {
        renderer.set_readback(gridrt::render::Readback::ALL);
        let start = Instant::now();
        for request in requests() {
            let frame = renderer.render(&scene, request.time).expect("frame");
            export::write_frame(&frame, request.number, &options).expect("write");
        }
        frames as f64 / start.elapsed().as_secs_f64()
    };
    let pipelined = |renderer: &mut Renderer<'_>| {
        let start = Instant::now();
        let summary = export::export_frames(renderer, &scene, requests(), &options, |event| {
            if let FrameEvent::Failed(failure) = event {
                panic!("{failure}");
            }
        });
        assert_eq!(summary.written, frames);
        frames as f64 / start.elapsed().as_secs_f64()
    };
    // Alternate the two, so drift on a shared machine hits both alike.
    let rounds = 3;
    let (mut serial, mut overlapped) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        serial.push(one_at_a_time(&mut renderer));
        overlapped.push(pipelined(&mut renderer));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (serial, overlapped) = (median(&mut serial), median(&mut overlapped));
    println!(
        "exporter {size}x{size}, {frames} frames, {} writers: one at a time {serial:.2} fps, \
         pipelined {overlapped:.2} fps, ratio {:.2} (median of {rounds})",
        options.workers,
        overlapped / serial
    );
    let _ = std::fs::remove_dir_all(&dir);
}
