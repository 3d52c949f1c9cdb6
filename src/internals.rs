//! The layers the public API stands on, public for tests, benchmarks and new stages; not a
//! stable API: WGSL shaders composed from `shaders/` ([`shader`]), kernels whose binding
//! layouts are reflected from the WGSL ([`kernel`]), GPU structs declared once ([`layout`]),
//! the device context ([`gpu`]), pass timing ([`timing`]), the data-parallel [`primitives`]
//! every grid build stands on, per-frame deformation and triangle setup ([`frame_setup`]),
//! the accelerators ([`camera_grid`], the light grids of [`shadow`], [`uniform_grid`],
//! [`lbvh`]), the bounces of secondary rays ([`secondary`]) and the CPU oracle
//! ([`reference`](mod@reference)).
//!
//! The files stay at `src/<module>`; inside the crate they keep their crate-root paths
//! (`crate::camera_grid`), outside they are `gridrt::internals::camera_grid`.

#[path = "camera_grid/mod.rs"]
pub mod camera_grid;

#[path = "frame_setup.rs"]
pub mod frame_setup;

#[path = "gpu.rs"]
pub mod gpu;

#[path = "kernel.rs"]
pub mod kernel;

#[path = "layout.rs"]
pub mod layout;

#[path = "lbvh/mod.rs"]
pub mod lbvh;

#[path = "primitives/mod.rs"]
pub mod primitives;

#[path = "reference/mod.rs"]
pub mod reference;

#[path = "secondary/mod.rs"]
pub mod secondary;

#[path = "shader.rs"]
pub mod shader;

#[path = "shadow/mod.rs"]
pub mod shadow;

#[path = "timing.rs"]
pub mod timing;

#[path = "uniform_grid/mod.rs"]
pub mod uniform_grid;
