//! Uses gridrt the way a dependent crate would: loads a scene (a path argument, or the
//! built-in dynamic scene), orbits a camera around it and writes PNGs plus a timing line per
//! frame.
//!
//! `cargo run --release --example orbit -- [SCENE] [OUT_DIR]`

use std::error::Error;
use std::path::PathBuf;

use gridrt::render::{RenderOptions, Renderer};
use gridrt::scene::{Camera, Scene};
use gridrt::Gpu;

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let scene = match args.next() {
        Some(path) => Scene::load(&path)?,
        None => Scene::builtin(),
    };
    let out_dir = PathBuf::from(args.next().unwrap_or_else(|| "out/orbit".into()));
    std::fs::create_dir_all(&out_dir)?;

    let gpu = Gpu::new()?;
    println!("{}", gpu.describe());
    let options = RenderOptions {
        width: 160,
        height: 120,
        ..Default::default()
    };
    let mut renderer = Renderer::new(&gpu, options)?;
    let base = scene.frame_inputs(0.0).camera;
    let radius = (base.eye - base.target).length();
    for step in 0..8 {
        let angle = step as f32 / 8.0 * std::f32::consts::TAU;
        let camera = Camera {
            eye: base.target + radius * glam::Vec3::new(angle.sin(), 0.4, angle.cos()),
            ..base
        };
        renderer.set_camera(Some(camera));
        let frame = renderer.render(&scene, step as f32 * 0.25)?;
        let path = out_dir.join(format!("orbit_{step}.png"));
        gridrt::export::write_png(&path, &frame)?;
        let gpu_ms: f64 = frame.stats.pass_ms.iter().map(|(_, ms)| ms).sum();
        println!(
            "{}: {gpu_ms:.1} ms GPU, {} pairs",
            path.display(),
            frame.stats.pairs
        );
    }
    Ok(())
}
