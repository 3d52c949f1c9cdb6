//! gridrt ray traces dynamic triangle scenes on any GPU through wgpu compute shaders,
//! rebuilding grid acceleration structures every frame (after Guntury & Narayanan,
//! *Raytracing Dynamic Scenes on the GPU Using Grids*, IEEE TVCG 2012).
//!
//! # What a program uses
//! - **The GPU**: [`Gpu::new`] makes a headless device from any adapter;
//!   [`Gpu::from_device`] adopts the device and queue a wgpu program already has (checked
//!   against [`Gpu::required_limits`]).
//! - **Scenes** ([`scene`]): [`scene::Scene::load`] reads OBJ, OBJ sequences, glTF and TOML
//!   files, [`scene::Scene::builtin`] needs none, and [`scene::SceneInput`] builds a scene from
//!   the caller's vertex and index arrays, whose vertices
//!   ([`scene::Scene::set_mesh_positions`]) and mesh transforms
//!   ([`scene::Scene::set_mesh_transform`]) may change every frame without re-sending the
//!   topology.
//! - **The renderer** ([`render`]): [`render::Renderer`] renders a scene at a time with
//!   [`render::RenderOptions`] (size, camera-grid parameters, shading, camera override) into a
//!   [`render::Frame`] (image, linear radiance, AOVs, [`render::FrameStats`]).
//!   [`render::Renderer::submit`] and [`render::Renderer::finish`] keep frames in flight,
//!   [`render::Readback`] chooses what is copied back to the CPU, and
//!   [`render::Renderer::outputs`] / [`render::Renderer::copy_image_to_texture`] use the frame
//!   on the GPU.
//! - **Any batch of rays** ([`trace`]): [`trace::Tracer`] traces closest hits or any-hit
//!   flags of rays from a slice or a GPU buffer through the per-frame uniform grid.
//! - **Files** ([`export`]): PNG, EXR and AOV EXR writers, and [`export::export_frames`], the
//!   pipelined animation exporter behind `gridrt render` (with [`export::Shard`] for render
//!   farms).
//! - **Errors**: every fallible call returns a typed error: [`GpuError`] for the device and
//!   rendering, [`scene::SceneError`] for files, [`scene::SceneInputError`] for caller data,
//!   [`export::ExportError`] / [`export::FrameFailure`] for files written.
//!
//! ```
//! use gridrt::render::{Readback, RenderOptions, Renderer};
//! use gridrt::scene::{MeshInput, SceneInput};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let gpu = gridrt::Gpu::new()?;
//! // A caller's mesh: a quad in front of the generated camera.
//! let positions = vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
//! let mut scene = SceneInput::new()
//!     .mesh(MeshInput::new("quad", positions.clone(), vec![[0, 1, 2], [0, 2, 3]]))
//!     .build()?;
//! let mut renderer = Renderer::new(&gpu, RenderOptions { width: 64, height: 64, ..Default::default() })?;
//! let frame = renderer.render(&scene, 0.0)?;
//! assert_eq!(frame.aovs.prim[32 * 64 + 32], 0, "the centre pixel sees triangle 0");
//!
//! // The caller's simulation moves the vertices; only they are uploaded.
//! let raised: Vec<[f32; 3]> = positions.iter().map(|p| [p[0], p[1] + 0.25, p[2]]).collect();
//! scene.set_mesh_positions(0, &raised, None)?;
//! renderer.set_readback(Readback { image: true, ..Readback::NONE });
//! let moved = renderer.render(&scene, 0.0)?;
//! assert_eq!(moved.rgba8.len(), 64 * 64 * 4);
//! assert!(moved.aovs.prim.is_empty(), "AOVs stayed on the GPU");
//! assert_ne!(moved.rgba8, frame.rgba8);
//! # Ok(())
//! # }
//! ```
//!
//! # Internals
//! Everything else lives under [`internals`]: the layers the renderer and the tracer stand
//! on (shader composition, reflected kernels, GPU structs, timing, the data-parallel
//! primitives, triangle setup, the four accelerators and the CPU oracle), public for tests,
//! benchmarks and new stages but not part of the stable surface.
//!
//! ```
//! use gridrt::Gpu;
//! use gridrt::internals::primitives::Scan;
//! # fn main() -> Result<(), gridrt::GpuError> {
//! let gpu = Gpu::new()?;
//! let input = gpu.upload("input", &[3u32, 1, 4, 1, 5], wgpu::BufferUsages::empty())?;
//! let output = gpu.storage_buffer("output", 20, wgpu::BufferUsages::empty())?;
//! let len = gpu.upload("len", &[5u32], wgpu::BufferUsages::empty())?;
//! let scan = Scan::exclusive(&gpu, 1024)?;
//! let mut encoder = gpu.encoder("scan");
//! {
//!     let mut pass = encoder.begin_compute_pass(&Default::default());
//!     scan.record(&gpu, &mut pass, &input, None, &output, &len)?;
//! }
//! gpu.submit_and_wait(encoder)?;
//! assert_eq!(gpu.read_buffer::<u32>(&output, 5)?, vec![0, 3, 4, 8, 9]);
//! # Ok(())
//! # }
//! ```

mod error;
pub mod export;
pub mod internals;
pub mod render;
pub mod scene;
pub mod trace;

pub use error::{GpuError, GpuResult};
pub use gpu::Gpu;

// The internals keep their crate-root paths inside the crate.
#[allow(unused_imports)]
use internals::{
    camera_grid, frame_setup, gpu, kernel, layout, lbvh, primitives, reference, secondary, shader,
    shadow, timing, uniform_grid,
};
