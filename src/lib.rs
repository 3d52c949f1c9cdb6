//! gridrt ray traces dynamic triangle scenes on any GPU through wgpu compute shaders,
//! rebuilding grid acceleration structures every frame (after Guntury & Narayanan,
//! *Raytracing Dynamic Scenes on the GPU Using Grids*, IEEE TVCG 2012).
//!
//! This layer is the foundation: the headless [`Gpu`] context, WGSL shaders composed from
//! `shaders/` ([`shader`]), kernels whose binding layouts are reflected from the WGSL
//! ([`kernel`]), GPU structs declared once ([`layout`]), pass timing ([`timing`]) and the
//! data-parallel [`primitives`] every grid build stands on.
//!
//! ```
//! use gridrt::{primitives::Scan, Gpu};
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

pub mod camera_grid;
pub mod error;
pub mod export;
pub mod frame_setup;
pub mod gpu;
pub mod kernel;
pub mod layout;
pub mod primitives;
pub mod reference;
pub mod render;
pub mod scene;
pub mod shader;
pub mod shadow;
pub mod timing;

pub use error::{GpuError, GpuResult};
pub use gpu::Gpu;
