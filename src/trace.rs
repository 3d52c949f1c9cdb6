//! [`Tracer`]: closest hits or any-hit flags of any batch of rays over a scene's triangles,
//! through the per-frame uniform grid and either of the paper's secondary-ray tracers.
//!
//! ```
//! use glam::Vec3;
//! use gridrt::trace::{Ray, Tracer, TracerOptions};
//! # fn main() -> Result<(), gridrt::GpuError> {
//! let gpu = gridrt::Gpu::new()?;
//! let mut tracer = Tracer::new(&gpu, TracerOptions::default())?;
//! // One triangle in the plane z = 0, hit from above and from below.
//! tracer.load_triangles(&[[Vec3::ZERO, Vec3::X, Vec3::Y]])?;
//! let down = Ray { origin: [0.25, 0.25, 1.0], t_min: 0.0, direction: [0.0, 0.0, -2.0], t_max: f32::INFINITY };
//! let short = Ray { t_max: 0.4, ..down };
//! let hits = tracer.closest_hits(&[down, short])?;
//! assert_eq!((hits[0].triangle, hits[0].t), (0, 0.5));
//! assert_eq!(hits[1].triangle, u32::MAX, "t_max ends the ray before the triangle");
//! assert_eq!(tracer.any_hits(&[down, short])?, vec![true, false]);
//! # Ok(())
//! # }
//! ```

use glam::{Mat4, Vec3};

use crate::error::{GpuError, GpuResult};
use crate::frame_setup::FrameSetup;
use crate::gpu::Gpu;
pub use crate::reference::RayHit;
use crate::scene::{Camera, DeformVertex, FrameInputs, Geometry, Material, Scene, Triangle};
use crate::uniform_grid::ivw::{TraceQuery, DEFAULT_STEP_BUDGET};
use crate::uniform_grid::{EcTracer, IvwTracer, RayBatch, UniformGrid};
/// The ray record, the grid's resolution rule and its default density, and the grid's
/// counters, as the tracer takes and reports them.
pub use crate::uniform_grid::{Ray, Resolution, UniformGridStats, DEFAULT_DENSITY};

/// Rays traced per GPU batch; longer slices are split.
pub const BATCH_RAYS: u32 = 1 << 20;
/// Rays per EC batch: EC stores every (cell, ray) pair, tens per ray, and one storage
/// binding may hold as little as 128 MiB.
pub const EC_BATCH_RAYS: u32 = 1 << 16;
/// IVW rounds recorded before the remaining ray count is read back.
const ROUNDS_PER_SUBMIT: u32 = 4;

/// Which secondary-ray tracer runs over the uniform grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Secondary {
    /// Independent Voxel Walk (Algorithm 2).
    Ivw,
    /// Enforced Coherence (Algorithm 3).
    Ec,
    /// Chosen per adapter: [`Secondary::for_adapter`].
    #[default]
    Auto,
}

impl Secondary {
    /// The tracer `Auto` picks on `adapter`. The paper found IVW faster on GPUs with caches
    /// and EC where memory is uncached; every adapter wgpu reaches today caches global
    /// memory, and on lavapipe IVW measured faster (BENCHMARKS.md), so IVW.
    pub fn for_adapter(_adapter: &wgpu::AdapterInfo) -> Secondary {
        Secondary::Ivw
    }
}

/// How a [`Tracer`] builds its grid and traces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracerOptions {
    /// The grid's resolution.
    pub resolution: Resolution,
    /// IVW, EC or the adapter's choice.
    pub secondary: Secondary,
    /// Single-sided triangles are not hit from behind (the renderer's rule); off: every
    /// triangle is hit from both sides.
    pub cull_back_faces: bool,
    /// IVW steps per invocation and round.
    pub step_budget: u32,
}

impl Default for TracerOptions {
    fn default() -> Self {
        TracerOptions {
            resolution: Resolution::default(),
            secondary: Secondary::Auto,
            cull_back_faces: false,
            step_budget: DEFAULT_STEP_BUDGET,
        }
    }
}

/// Why a ray of a batch cannot be traced.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BadRay {
    /// A component is NaN.
    #[error("ray {index}: {component} is NaN")]
    NaN {
        /// The ray's index in the batch.
        index: usize,
        /// Which component (`origin.x` ... `t_max`).
        component: &'static str,
    },
    /// The origin or direction is infinite.
    #[error("ray {index}: {component} is infinite")]
    Infinite {
        /// The ray's index in the batch.
        index: usize,
        /// Which component.
        component: &'static str,
    },
    /// The direction is the zero vector.
    #[error("ray {index}: the direction is zero")]
    ZeroDirection {
        /// The ray's index in the batch.
        index: usize,
    },
    /// Every component of the direction is subnormal (or zero): GPUs may flush such values
    /// to zero, so whether the ray hits anything would depend on the adapter.
    #[error(
        "ray {index}: the direction is subnormal (every component below {:e} in magnitude)",
        f32::MIN_POSITIVE
    )]
    SubnormalDirection {
        /// The ray's index in the batch.
        index: usize,
    },
}

/// The first ray of `rays` that cannot be traced, if any: NaN anywhere, an infinite origin
/// or direction, or a zero or subnormal direction (t_min and t_max may be infinite).
pub fn check_rays(rays: &[Ray]) -> Result<(), BadRay> {
    const NAMES: [&str; 8] = [
        "origin.x",
        "origin.y",
        "origin.z",
        "t_min",
        "direction.x",
        "direction.y",
        "direction.z",
        "t_max",
    ];
    for (index, ray) in rays.iter().enumerate() {
        let values: [f32; 8] = bytemuck::cast(*ray);
        for (k, v) in values.iter().enumerate() {
            if v.is_nan() {
                return Err(BadRay::NaN {
                    index,
                    component: NAMES[k],
                });
            }
            if v.is_infinite() && k != 3 && k != 7 {
                return Err(BadRay::Infinite {
                    index,
                    component: NAMES[k],
                });
            }
        }
        if ray.direction == [0.0; 3] {
            return Err(BadRay::ZeroDirection { index });
        }
        if ray.direction.iter().all(|c| c.abs() < f32::MIN_POSITIVE) {
            return Err(BadRay::SubnormalDirection { index });
        }
    }
    Ok(())
}

/// Traces batches of rays over one loaded scene.
pub struct Tracer<'g> {
    gpu: &'g Gpu,
    options: TracerOptions,
    secondary: Secondary,
    setup: FrameSetup,
    grid: UniformGrid,
    ivw: IvwTracer,
    ec: Option<EcTracer>,
    rays: wgpu::Buffer,
    hits: wgpu::Buffer,
    loaded: bool,
}

impl<'g> Tracer<'g> {
    /// A tracer with no scene loaded yet.
    pub fn new(gpu: &'g Gpu, options: TracerOptions) -> GpuResult<Self> {
        let secondary = match options.secondary {
            Secondary::Auto => Secondary::for_adapter(&gpu.adapter_info),
            chosen => chosen,
        };
        let none = wgpu::BufferUsages::empty();
        Ok(Tracer {
            gpu,
            options,
            secondary,
            setup: FrameSetup::new(gpu)?,
            grid: UniformGrid::new(gpu, options.resolution, 1, 1 << 10)?,
            ivw: IvwTracer::new(gpu, 1, options.step_budget)?,
            ec: None,
            rays: gpu.storage_buffer("tracer rays", 32, none)?,
            hits: gpu.storage_buffer("tracer hits", 16, none)?,
            loaded: false,
        })
    }

    /// The tracer in use ([`Secondary::Auto`] resolved).
    pub fn secondary(&self) -> Secondary {
        self.secondary
    }

    /// The triangle setup of the loaded scene (its GPU triangles).
    pub fn setup(&self) -> &FrameSetup {
        &self.setup
    }

    /// The uniform grid of the loaded scene.
    pub fn grid(&self) -> &UniformGrid {
        &self.grid
    }

    /// Loads `scene` posed at `time` (triangle ids are the scene's, as in the AOVs).
    pub fn load_scene(&mut self, scene: &Scene, time: f32) -> GpuResult<()> {
        let geometry = scene.geometry_at(time);
        self.load(&geometry, &scene.materials, &scene.frame_inputs(time))
    }

    /// Loads a triangle soup (triangle `i` gets id `i`; every triangle double-sided).
    ///
    /// Corners with the same bits become one vertex, so a soup cut from a mesh takes the
    /// mesh's vertex buffer (about half a vertex a triangle, not three), which is what limits
    /// the largest soup; the corners the kernels read are unchanged.
    pub fn load_triangles(&mut self, triangles: &[[Vec3; 3]]) -> GpuResult<()> {
        let mut vertices = Vec::new();
        let mut index_of = std::collections::HashMap::new();
        let mut index = |p: Vec3| {
            *index_of
                .entry(p.to_array().map(f32::to_bits))
                .or_insert_with(|| {
                    vertices.push(DeformVertex {
                        position: p.to_array(),
                        weights: [1.0, 0.0, 0.0, 0.0],
                        ..bytemuck::Zeroable::zeroed()
                    });
                    (vertices.len() - 1) as u32
                })
        };
        let triangles: Vec<Triangle> = triangles
            .iter()
            .map(|t| Triangle {
                indices: t.map(&mut index),
                material: 0,
            })
            .collect();
        let geometry = Geometry {
            vertices,
            morph_deltas: Vec::new(),
            triangles,
            meshes: Vec::new(),
        };
        let material = Material {
            double_sided: true,
            ..Material::fallback()
        };
        let inputs = FrameInputs {
            time: 0.0,
            palette: vec![Mat4::IDENTITY],
            morph_weights: Vec::new(),
            camera: Camera {
                eye: Vec3::Z,
                target: Vec3::ZERO,
                up: Vec3::Y,
                fov_y_degrees: 45.0,
                width: 1,
                height: 1,
            },
            lights: Vec::new(),
        };
        self.load(&geometry, &[material], &inputs)
    }

    fn load(
        &mut self,
        geometry: &Geometry,
        materials: &[Material],
        inputs: &FrameInputs,
    ) -> GpuResult<()> {
        let gpu = self.gpu;
        self.setup.upload_geometry(gpu, geometry, materials)?;
        self.setup.upload_frame(gpu, inputs)?;
        let triangles = self.setup.triangle_count();
        self.grid.reserve_triangles(gpu, triangles)?;
        if self.grid.pair_capacity() < triangles.saturating_mul(8) {
            self.grid.grow_for(gpu, triangles.saturating_mul(8))?;
        }
        // Each growth covers what the build asked for: one redo at most.
        for _ in 0..3 {
            let mut encoder = gpu.encoder("tracer build");
            encoder.clear_buffer(self.grid.overflow_buffer(), 0, None);
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                self.setup.record(gpu, &mut pass)?;
                self.grid.record(gpu, &mut pass, &self.setup)?;
            }
            gpu.submit_and_wait(encoder)?;
            let needed = gpu.read_buffer::<u32>(self.grid.overflow_buffer(), 1)?[0];
            if needed == 0 {
                self.loaded = true;
                return Ok(());
            }
            self.grid.grow_for(gpu, needed)?;
        }
        Err(GpuError::InvalidArgument(
            "uniform grid build still overflows after regrowing".into(),
        ))
    }

    /// The (cell, ray) pairs of the last EC batch (a readback; `None` before EC ran).
    pub fn ec_pair_count(&self) -> GpuResult<Option<u32>> {
        self.ec
            .as_ref()
            .map(|ec| ec.read_pair_count(self.gpu))
            .transpose()
    }

    /// The loaded grid's resolution and pair counts (a readback).
    pub fn grid_stats(&self) -> GpuResult<UniformGridStats> {
        self.grid.read_stats(self.gpu)
    }

    /// The closest hit of every ray (`t_min < t < t_max`); [`RayHit::MISS`] where none.
    pub fn closest_hits(&mut self, rays: &[Ray]) -> GpuResult<Vec<RayHit>> {
        self.trace_slice(rays, false)
    }

    /// Whether anything is hit with `t_min < t < t_max`, per ray.
    pub fn any_hits(&mut self, rays: &[Ray]) -> GpuResult<Vec<bool>> {
        Ok(self
            .trace_slice(rays, true)?
            .iter()
            .map(RayHit::is_hit)
            .collect())
    }

    fn trace_slice(&mut self, rays: &[Ray], any_hit: bool) -> GpuResult<Vec<RayHit>> {
        check_rays(rays).map_err(|e| GpuError::InvalidArgument(e.to_string()))?;
        let mut out = Vec::with_capacity(rays.len());
        let batch_rays = match self.secondary {
            Secondary::Ec => EC_BATCH_RAYS,
            _ => BATCH_RAYS,
        };
        for batch in rays.chunks(batch_rays as usize) {
            let count = batch.len() as u32;
            self.reserve_rays(count)?;
            self.gpu
                .queue
                .write_buffer(&self.rays, 0, bytemuck::cast_slice(batch));
            let rays = self.rays.clone();
            let hits = self.hits.clone();
            self.trace_buffer(&rays, count, &hits, any_hit)?;
            out.extend(self.gpu.read_buffer::<RayHit>(&hits, batch.len())?);
        }
        Ok(out)
    }

    fn reserve_rays(&mut self, count: u32) -> GpuResult<()> {
        let gpu = self.gpu;
        if count > self.ivw.ray_capacity() {
            let capacity = count
                .max(self.ivw.ray_capacity().saturating_mul(2))
                .min(BATCH_RAYS);
            self.ivw = IvwTracer::new(gpu, capacity, self.options.step_budget)?;
            let none = wgpu::BufferUsages::empty();
            self.rays = gpu.storage_buffer("tracer rays", 32 * u64::from(capacity), none)?;
            self.hits = gpu.storage_buffer("tracer hits", 16 * u64::from(capacity), none)?;
        }
        Ok(())
    }

    /// Traces `count` `Ray` records of a GPU buffer into `hits` (`RayHit` per ray; with
    /// `any_hit` some hit rather than the closest). Rays are not checked: NaN rays miss.
    pub fn trace_buffer(
        &mut self,
        rays: &wgpu::Buffer,
        count: u32,
        hits: &wgpu::Buffer,
        any_hit: bool,
    ) -> GpuResult<()> {
        if !self.loaded {
            return Err(GpuError::InvalidArgument(
                "no scene loaded into the tracer".into(),
            ));
        }
        if count == 0 {
            return Ok(());
        }
        if count > self.ivw.ray_capacity() {
            self.reserve_rays(count.min(BATCH_RAYS))?;
            if count > self.ivw.ray_capacity() {
                return Err(GpuError::InvalidArgument(format!(
                    "{count} rays in one buffer; at most {BATCH_RAYS}"
                )));
            }
        }
        let query = TraceQuery {
            any_hit,
            cull_back_faces: self.options.cull_back_faces,
            cull_front_faces: false,
        };
        match self.secondary {
            Secondary::Ec => self.trace_ec(rays, count, hits, query),
            _ => self.trace_ivw(rays, count, hits, query),
        }
    }

    fn trace_ivw(
        &mut self,
        rays: &wgpu::Buffer,
        count: u32,
        hits: &wgpu::Buffer,
        query: TraceQuery,
    ) -> GpuResult<()> {
        let gpu = self.gpu;
        let stats = self.grid.read_stats(gpu)?;
        // A walk steps through at most the sum of the dims cells and tests at most every
        // pair once: a bound on its rounds.
        let dims = stats.info.dims;
        let steps = u64::from(dims[0] + dims[1] + dims[2] + 3) + u64::from(stats.pairs);
        let max_rounds = steps.div_ceil(u64::from(self.ivw.budget())) + 1;
        let mut encoder = gpu.encoder("ivw");
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            self.ivw.record(
                gpu,
                &mut pass,
                &self.grid,
                &self.setup,
                rays,
                hits,
                count,
                query,
                ROUNDS_PER_SUBMIT,
            )?;
        }
        gpu.submit_and_wait(encoder)?;
        let mut done = ROUNDS_PER_SUBMIT;
        loop {
            let left = gpu.read_buffer::<u32>(self.ivw.remaining(done), 1)?[0];
            if left == 0 {
                return Ok(());
            }
            if u64::from(done) > max_rounds {
                return Err(GpuError::InvalidArgument(format!(
                    "IVW: {left} rays still walking after {done} rounds (bound {max_rounds})"
                )));
            }
            let mut encoder = gpu.encoder("ivw rounds");
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                let batch = RayBatch {
                    rays,
                    ray_count: self.ivw.given_count(),
                };
                self.ivw.record_more(
                    gpu,
                    &mut pass,
                    &self.grid,
                    &self.setup,
                    batch,
                    hits,
                    done,
                    ROUNDS_PER_SUBMIT,
                )?;
            }
            gpu.submit_and_wait(encoder)?;
            done += ROUNDS_PER_SUBMIT;
        }
    }

    fn trace_ec(
        &mut self,
        rays: &wgpu::Buffer,
        count: u32,
        hits: &wgpu::Buffer,
        query: TraceQuery,
    ) -> GpuResult<()> {
        let gpu = self.gpu;
        let capacity = self.ivw.ray_capacity();
        if !self
            .ec
            .as_ref()
            .is_some_and(|ec| ec.fits(&self.grid, count))
        {
            self.ec = Some(EcTracer::new(
                gpu,
                &self.grid,
                capacity,
                capacity.saturating_mul(16),
            )?);
        }
        // Each growth covers what the batch asked for: one redo at most.
        for _ in 0..3 {
            let ec = self.ec.as_ref().expect("made above");
            let mut encoder = gpu.encoder("ec");
            encoder.clear_buffer(ec.overflow_buffer(), 0, None);
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                ec.record(
                    gpu,
                    &mut pass,
                    &self.grid,
                    &self.setup,
                    rays,
                    hits,
                    count,
                    query,
                )?;
            }
            gpu.submit_and_wait(encoder)?;
            let needed = gpu.read_buffer::<u32>(ec.overflow_buffer(), 1)?[0];
            if needed == 0 {
                return Ok(());
            }
            self.ec = Some(ec.grow_for(gpu, &self.grid, needed)?);
        }
        Err(GpuError::InvalidArgument(
            "EC (cell, ray) pairs still overflow after regrowing".into(),
        ))
    }
}
