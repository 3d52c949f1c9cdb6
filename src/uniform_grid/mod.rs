//! The uniform grid in object space for rays with no common origin (the paper's section 5),
//! rebuilt from the frame's triangles on the GPU after Kalojanov & Slusallek, one phase per
//! shader in the order they run ([`build`]): `uniform_grid_count.wgsl` (resolution from the
//! scene box, candidate cells per triangle), the exclusive [`Scan`](crate::primitives::Scan),
//! `uniform_grid_emit.wgsl` (one invocation per candidate, a triangle-box overlap test),
//! the [`RadixSort`](crate::primitives::RadixSort) by cell and `uniform_grid_cells.wgsl`
//! (cell ranges). Two tracers run over it with the same results: the Independent Voxel Walk
//! ([`ivw`], Algorithm 2) and Enforced Coherence ([`ec`], Algorithm 3). [`cpu`] mirrors the
//! build.
//!
//! Triangles are binned into cell boxes widened by 1/64 of a cell plus a few ulps of the
//! scene's coordinates, so that rounding in the binning and in a ray's walk never loses a
//! triangle at a cell boundary: a walk may stop once its best hit lies before the exit of the
//! current cell. A walk's f32 cell exits carry rounding of about 2 ulps of the distance from
//! the ray's origin, so that holds for origins within about 30000 cells of the grid (a
//! thousand scene sizes at the default density); beyond, hits at cell boundaries may be lost.

pub mod build;
pub mod cpu;
pub mod ec;
pub mod ivw;

pub use build::{UniformGrid, UniformGridStats};
pub use ec::EcTracer;
pub use ivw::IvwTracer;

/// Cells per triangle by default (the paper's lambda): measured in BENCHMARKS.md.
pub const DEFAULT_DENSITY: f32 = 2.0;
/// Most cells along one axis.
pub const MAX_AXIS_CELLS: u32 = 1024;
/// Most cells of a grid (a cell range is 8 bytes).
pub const MAX_CELLS: u32 = 1 << 24;

crate::gpu_struct! {
    /// One ray of a batch, the 32-byte record of `gridrt trace` files: the ray is
    /// `origin + t * direction` for `t_min < t < t_max` (direction not necessarily unit).
    pub struct Ray {
        pub origin: [f32; 3],
        pub t_min: f32,
        pub direction: [f32; 3],
        pub t_max: f32,
    }
}

/// A ray buffer and its count, both on the GPU, as the stage that made the rays left them:
/// what the in-frame tracers ([`IvwTracer::record_batch`], [`crate::lbvh::LbvhTracer`]) take.
#[derive(Clone, Copy, Debug)]
pub struct RayBatch<'a> {
    /// `array<Ray>` ([`Ray`]).
    pub rays: &'a wgpu::Buffer,
    /// Word 0: the number of rays.
    pub ray_count: &'a wgpu::Buffer,
}

impl RayBatch<'_> {
    /// How many rays the ray buffer holds: the most any count on the GPU can ask for.
    pub fn rays_held(&self) -> u64 {
        self.rays.size() / std::mem::size_of::<Ray>() as u64
    }
}

crate::gpu_struct! {
    /// The grid the build resolves on the GPU (`shaders/shared/uniform_grid.wgsl`).
    pub struct UniformGridInfo {
        pub origin: [f32; 3],
        pub cell_count: u32,
        pub cell_size: [f32; 3],
        pub triangle_count: u32,
        pub inv_cell_size: [f32; 3],
        pub margin_abs: f32,
        pub dims: [u32; 3],
        pub invalid_key: u32,
    }
}

crate::gpu_struct! {
    /// Build parameters (`shaders/uniform_grid_count.wgsl`).
    pub struct UniformGridParams {
        pub triangle_count: u32,
        pub target_cells: u32,
        pub max_cells: u32,
        pub fixed_resolution: u32,
        pub max_axis_cells: u32,
        pub pair_capacity: u32,
        pub contraction_guard: u32,
        pub _pad: u32,
    }
}

/// How the grid's resolution is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Resolution {
    /// About `lambda x N` cells for N triangles, cubic cells shaped to the scene box.
    Density(f32),
    /// `n^3` cells whatever the scene (the paper's analysis used 128).
    Fixed(u32),
}

impl Default for Resolution {
    fn default() -> Self {
        Resolution::Density(DEFAULT_DENSITY)
    }
}

impl Resolution {
    /// The build parameters' `(target_cells, max_cells, fixed_resolution)` for `triangles`.
    pub(crate) fn cell_budget(self, triangles: u32) -> Result<(u32, u32, u32), String> {
        match self {
            Resolution::Density(lambda) => {
                if !(lambda > 0.0 && lambda.is_finite()) {
                    return Err(format!("grid density must be positive, got {lambda}"));
                }
                let wanted = (f64::from(lambda) * f64::from(triangles.max(1))).ceil();
                let cells = wanted.clamp(1.0, f64::from(MAX_CELLS)) as u32;
                Ok((cells, cells, 0))
            }
            Resolution::Fixed(n) => {
                if n == 0 || n > 256 {
                    return Err(format!("fixed grid resolution must be 1..=256, got {n}"));
                }
                Ok((n * n * n, n * n * n, n))
            }
        }
    }
}
