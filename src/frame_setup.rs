//! Per-frame triangle setup on the GPU: animated world-space vertices (`deform_vertices.wgsl`),
//! then per-triangle corners (what the tracers test), flags and bounds, and the scene bounds
//! (`triangle_setup.wgsl`). Static arrays are uploaded when the geometry changes; each frame
//! uploads only the palette and the morph weights, into buffers that are reused (grown only
//! when a frame needs more). [`cpu`] holds the references.

use glam::Vec3;

use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::kernel::Kernel;
use crate::scene::{FrameInputs, Geometry, Material};

crate::gpu_struct! {
    /// Parameters of `shaders/deform_vertices.wgsl`.
    pub struct DeformParams {
        pub vertex_count: u32,
        pub palette_len: u32,
        pub morph_delta_count: u32,
        pub morph_weight_count: u32,
    }
}

crate::gpu_struct! {
    /// Parameters of `shaders/triangle_setup.wgsl`.
    pub struct SetupParams {
        pub triangle_count: u32,
        pub vertex_count: u32,
        pub material_count: u32,
        pub contraction_guard: u32,
    }
}

/// The `triangle_flags` bits the setup pass writes and the tracers read.
pub use crate::camera_grid::gpu::{TRIANGLE_DOUBLE_SIDED, TRIANGLE_VALID};
use crate::camera_grid::Sidedness;

/// A storage buffer that keeps its allocation while what it must hold fits.
struct GrowableBuffer {
    label: &'static str,
    buffer: wgpu::Buffer,
    capacity: u64,
    /// The most bytes it may hold: one storage binding, or two windows of one buffer.
    limit: u64,
}

impl GrowableBuffer {
    fn new(gpu: &Gpu, label: &'static str, bytes: u64) -> GpuResult<Self> {
        Self::within(gpu, label, bytes, gpu.max_storage_binding())
    }

    /// A buffer bound in two windows ([`crate::kernel::WINDOWED`]) of `element_bytes` elements.
    fn windowed(gpu: &Gpu, label: &'static str, element_bytes: u64) -> GpuResult<Self> {
        Self::within(
            gpu,
            label,
            crate::kernel::windowed_min_bytes(gpu, element_bytes),
            crate::kernel::windowed_max_bytes(gpu, element_bytes),
        )
    }

    fn within(gpu: &Gpu, label: &'static str, bytes: u64, limit: u64) -> GpuResult<Self> {
        let capacity = bytes.max(16);
        Ok(GrowableBuffer {
            label,
            buffer: gpu.storage_buffer_within(
                label,
                capacity,
                wgpu::BufferUsages::empty(),
                limit,
            )?,
            capacity,
            limit,
        })
    }

    /// Makes room for `bytes`; returns whether the buffer was reallocated.
    fn reserve(&mut self, gpu: &Gpu, bytes: u64) -> GpuResult<bool> {
        if bytes <= self.capacity {
            return Ok(false);
        }
        // Grow geometrically so a slowly growing scene reallocates rarely, but never past the
        // limit when `bytes` itself fits.
        let capacity = bytes
            .max(self.capacity + self.capacity / 2)
            .min(self.limit.max(bytes));
        self.buffer = gpu.storage_buffer_within(
            self.label,
            capacity,
            wgpu::BufferUsages::empty(),
            self.limit,
        )?;
        self.capacity = capacity;
        Ok(true)
    }

    fn write(&mut self, gpu: &Gpu, bytes: &[u8]) -> GpuResult<bool> {
        let grown = self.reserve(gpu, bytes.len() as u64)?;
        if !bytes.is_empty() {
            gpu.queue.write_buffer(&self.buffer, 0, bytes);
        }
        Ok(grown)
    }
}

/// The GPU's per-frame geometry of one scene.
pub struct FrameSetup {
    deform: Kernel,
    setup: Kernel,
    reset_bounds: Kernel,
    deform_params: wgpu::Buffer,
    setup_params: wgpu::Buffer,
    vertices: GrowableBuffer,
    uvs: GrowableBuffer,
    morph_deltas: GrowableBuffer,
    morph_weights: GrowableBuffer,
    palette: GrowableBuffer,
    triangles: GrowableBuffer,
    material_double_sided: GrowableBuffer,
    positions: GrowableBuffer,
    normals: GrowableBuffer,
    triangle_vertices: GrowableBuffer,
    triangle_flags: GrowableBuffer,
    triangle_bounds: GrowableBuffer,
    scene_bounds: wgpu::Buffer,
    triangle_count: wgpu::Buffer,
    counts: SetupParams,
    has_vertex_normals: bool,
    sidedness: Sidedness,
    morph_delta_count: u32,
    groups: Option<[wgpu::BindGroup; 3]>,
}

impl FrameSetup {
    /// Empty buffers, grown by the first upload.
    pub fn new(gpu: &Gpu) -> GpuResult<Self> {
        let grow = |label| GrowableBuffer::new(gpu, label, 0);
        Ok(FrameSetup {
            deform: Kernel::new(gpu, "deform_vertices.wgsl", "deform", &[])?,
            setup: Kernel::new(gpu, "triangle_setup.wgsl", "setup", &[])?,
            reset_bounds: Kernel::new(gpu, "triangle_setup.wgsl", "reset_bounds", &[])?,
            deform_params: gpu.uniform("deform params", &DeformParams::default()),
            setup_params: gpu.uniform("setup params", &SetupParams::default()),
            vertices: GrowableBuffer::windowed(gpu, "rest vertices", 80)?,
            uvs: grow("vertex uvs")?,
            morph_deltas: GrowableBuffer::new(gpu, "morph deltas", 32)?,
            morph_weights: grow("morph weights")?,
            palette: GrowableBuffer::new(gpu, "palette", 64)?,
            triangles: grow("triangles")?,
            material_double_sided: grow("material sidedness")?,
            positions: grow("world positions")?,
            normals: grow("world normals")?,
            triangle_vertices: GrowableBuffer::windowed(gpu, "triangle vertices", 48)?,
            triangle_flags: grow("triangle flags")?,
            triangle_bounds: GrowableBuffer::new(gpu, "triangle bounds", 32)?,
            scene_bounds: gpu.storage_buffer("scene bounds", 24, wgpu::BufferUsages::empty())?,
            triangle_count: gpu.storage_buffer(
                "triangle count",
                4,
                wgpu::BufferUsages::INDIRECT,
            )?,
            counts: SetupParams::default(),
            has_vertex_normals: false,
            sidedness: Sidedness::Mixed,
            morph_delta_count: 0,
            groups: None,
        })
    }

    /// Uploads the static arrays; call when the scene's geometry key changes.
    pub fn upload_geometry(
        &mut self,
        gpu: &Gpu,
        geometry: &Geometry,
        materials: &[Material],
    ) -> GpuResult<()> {
        check_scene_fits(gpu, geometry)?;
        let vertex_count = geometry.vertices.len() as u64;
        let triangle_count = geometry.triangles.len() as u64;
        let sidedness: Vec<u32> = materials
            .iter()
            .map(|m| u32::from(m.double_sided))
            .collect();
        let mut grown = self
            .vertices
            .write(gpu, bytemuck::cast_slice(&geometry.vertices))?;
        let uvs: Vec<[f32; 2]> = geometry.vertices.iter().map(|v| v.uv).collect();
        grown |= self.uvs.write(gpu, bytemuck::cast_slice(&uvs))?;
        grown |= self
            .morph_deltas
            .write(gpu, bytemuck::cast_slice(&geometry.morph_deltas))?;
        grown |= self
            .triangles
            .write(gpu, bytemuck::cast_slice(&geometry.triangles))?;
        grown |= self
            .material_double_sided
            .write(gpu, bytemuck::cast_slice(&sidedness))?;
        grown |= self.positions.reserve(gpu, 16 * vertex_count)?;
        grown |= self.normals.reserve(gpu, 16 * vertex_count)?;
        grown |= self.triangle_vertices.reserve(gpu, 48 * triangle_count)?;
        grown |= self.triangle_flags.reserve(gpu, 4 * triangle_count)?;
        grown |= self.triangle_bounds.reserve(gpu, 32 * triangle_count)?;
        if grown {
            self.groups = None;
        }
        // Triangles naming no material are never valid, so never traced.
        self.sidedness = Sidedness::of(
            geometry
                .triangles
                .iter()
                .filter_map(|t| materials.get(t.material as usize))
                .map(|m| m.double_sided),
        );
        let zero = [0.0; 3];
        self.has_vertex_normals = geometry.vertices.iter().any(|v| v.normal != zero)
            || geometry.morph_deltas.iter().any(|d| d.normal != zero);
        self.counts = SetupParams {
            triangle_count: triangle_count as u32,
            vertex_count: vertex_count as u32,
            material_count: materials.len() as u32,
            contraction_guard: 0,
        };
        self.morph_delta_count = geometry.morph_deltas.len() as u32;
        gpu.queue
            .write_buffer(&self.setup_params, 0, bytemuck::bytes_of(&self.counts));
        gpu.queue.write_buffer(
            &self.triangle_count,
            0,
            bytemuck::bytes_of(&self.counts.triangle_count),
        );
        Ok(())
    }

    /// Rewrites the rest vertices from `first` on (after the caller moved them), keeping the
    /// topology and everything else uploaded; the range must lie within the uploaded ones.
    pub fn update_vertices(
        &self,
        gpu: &Gpu,
        first: u32,
        vertices: &[crate::scene::DeformVertex],
    ) -> GpuResult<()> {
        let end = u64::from(first) + vertices.len() as u64;
        if end > u64::from(self.counts.vertex_count) {
            return Err(crate::error::GpuError::InvalidArgument(format!(
                "vertices {first}..{end} lie beyond the {} uploaded",
                self.counts.vertex_count
            )));
        }
        if !vertices.is_empty() {
            let offset =
                u64::from(first) * std::mem::size_of::<crate::scene::DeformVertex>() as u64;
            gpu.queue.write_buffer(
                &self.vertices.buffer,
                offset,
                bytemuck::cast_slice(vertices),
            );
            let uvs: Vec<[f32; 2]> = vertices.iter().map(|v| v.uv).collect();
            gpu.queue.write_buffer(
                &self.uvs.buffer,
                8 * u64::from(first),
                bytemuck::cast_slice(&uvs),
            );
        }
        Ok(())
    }

    /// Uploads one frame's palette and morph weights.
    pub fn upload_frame(&mut self, gpu: &Gpu, inputs: &FrameInputs) -> GpuResult<()> {
        let mut grown = self
            .palette
            .write(gpu, bytemuck::cast_slice(&inputs.palette))?;
        grown |= self
            .morph_weights
            .write(gpu, bytemuck::cast_slice(&inputs.morph_weights))?;
        if grown {
            self.groups = None;
        }
        let params = DeformParams {
            vertex_count: self.counts.vertex_count,
            palette_len: inputs.palette.len() as u32,
            morph_delta_count: self.morph_delta_count,
            morph_weight_count: inputs.morph_weights.len() as u32,
        };
        gpu.queue
            .write_buffer(&self.deform_params, 0, bytemuck::bytes_of(&params));
        Ok(())
    }

    fn bind_groups(&self, gpu: &Gpu) -> GpuResult<[wgpu::BindGroup; 3]> {
        Ok([
            self.deform.bind(
                gpu,
                &[
                    ("params", &self.deform_params),
                    ("rest_vertices", &self.vertices.buffer),
                    ("morph_deltas", &self.morph_deltas.buffer),
                    ("morph_weights", &self.morph_weights.buffer),
                    ("palette", &self.palette.buffer),
                    ("positions_out", &self.positions.buffer),
                    ("normals_out", &self.normals.buffer),
                ],
            )?,
            self.reset_bounds
                .bind(gpu, &[("scene_bounds", &self.scene_bounds)])?,
            self.setup.bind(
                gpu,
                &[
                    ("params", &self.setup_params),
                    ("triangles", &self.triangles.buffer),
                    ("positions", &self.positions.buffer),
                    ("material_double_sided", &self.material_double_sided.buffer),
                    ("triangle_vertices", &self.triangle_vertices.buffer),
                    ("triangle_flags", &self.triangle_flags.buffer),
                    ("triangle_bounds", &self.triangle_bounds.buffer),
                    ("scene_bounds", &self.scene_bounds),
                ],
            )?,
        ])
    }

    /// Records deformation and triangle setup for the uploaded frame.
    pub fn record(&mut self, gpu: &Gpu, pass: &mut wgpu::ComputePass<'_>) -> GpuResult<()> {
        if self.groups.is_none() {
            self.groups = Some(self.bind_groups(gpu)?);
        }
        let [deform, reset, setup] = self.groups.as_ref().expect("bound above");
        self.deform
            .dispatch(pass, deform, self.counts.vertex_count.div_ceil(256));
        self.reset_bounds.dispatch(pass, reset, 1);
        self.setup
            .dispatch(pass, setup, self.counts.triangle_count.div_ceil(256));
        Ok(())
    }

    /// Triangles in the uploaded geometry.
    pub fn triangle_count(&self) -> u32 {
        self.counts.triangle_count
    }

    /// One u32: the triangle count, for stages that read counts from the GPU.
    pub fn triangle_count_buffer(&self) -> &wgpu::Buffer {
        &self.triangle_count
    }

    /// The rest-pose `DeformVertex` array. It may exceed one storage binding: kernels bind it
    /// as two windows ([`crate::kernel::WINDOWED`]).
    pub fn rest_vertices(&self) -> &wgpu::Buffer {
        &self.vertices.buffer
    }

    /// `vec2<f32>` texture coordinates, one per vertex (those of the rest vertices, kept apart
    /// so shading reads 8 bytes a vertex from one binding).
    pub fn uvs(&self) -> &wgpu::Buffer {
        &self.uvs.buffer
    }

    /// The `Triangle` array (indices and material).
    pub fn triangles(&self) -> &wgpu::Buffer {
        &self.triangles.buffer
    }

    /// Vertices in the uploaded geometry.
    pub fn vertex_count(&self) -> u32 {
        self.counts.vertex_count
    }

    /// Whether any vertex of the uploaded geometry has a nonzero normal, at rest or in a morph
    /// target (else every world normal is zero, or NaN under a non-finite transform).
    pub fn has_vertex_normals(&self) -> bool {
        self.has_vertex_normals
    }

    /// What the uploaded geometry's triangles are as to facing (each one's material's
    /// double-sidedness), for the tracers compiled per case ([`GpuCameraGrid::set_sidedness`]).
    ///
    /// [`GpuCameraGrid::set_sidedness`]: crate::camera_grid::GpuCameraGrid::set_sidedness
    pub fn sidedness(&self) -> Sidedness {
        self.sidedness
    }

    /// `vec4<f32>` world positions, one per vertex.
    pub fn positions(&self) -> &wgpu::Buffer {
        &self.positions.buffer
    }

    /// `vec4<f32>` unit world normals (zero where the vertex has none), one per vertex.
    pub fn normals(&self) -> &wgpu::Buffer {
        &self.normals.buffer
    }

    /// `vec4<f32>` world corners, three per triangle (`w` = 1), all zero for a triangle
    /// that is not [`TRIANGLE_VALID`]: what every tracer tests. It may exceed one storage
    /// binding: kernels bind it as two windows ([`crate::kernel::WINDOWED`]).
    pub fn triangle_vertices(&self) -> &wgpu::Buffer {
        &self.triangle_vertices.buffer
    }

    /// u32 per triangle: [`TRIANGLE_VALID`], [`TRIANGLE_DOUBLE_SIDED`].
    pub fn triangle_flags(&self) -> &wgpu::Buffer {
        &self.triangle_flags.buffer
    }

    /// Two `vec4<f32>` (min, max corner) per triangle.
    pub fn triangle_bounds(&self) -> &wgpu::Buffer {
        &self.triangle_bounds.buffer
    }

    /// Six u32 order-preserving keys of the scene bounds (min xyz, max xyz); see
    /// [`cpu::key_to_f32`].
    pub fn scene_bounds(&self) -> &wgpu::Buffer {
        &self.scene_bounds
    }

    /// Reads the scene bounds back (for tests and statistics, not inside a frame).
    pub fn read_scene_bounds(&self, gpu: &Gpu) -> GpuResult<(Vec3, Vec3)> {
        let keys: Vec<u32> = gpu.read_buffer(&self.scene_bounds, 6)?;
        let f = |i: usize| cpu::key_to_f32(keys[i]);
        Ok((Vec3::new(f(0), f(1), f(2)), Vec3::new(f(3), f(4), f(5))))
    }
}

/// Bytes a triangle of the corner buffer (3 x vec4), bound as two windows of one buffer.
const CORNER_BYTES: u64 = 48;
/// Bytes a triangle of the largest per-triangle buffers bound whole (bounds: 2 x vec4).
const WHOLE_TRIANGLE_BYTES: u64 = 32;
/// Bytes a vertex of the rest-vertex buffer, bound as two windows of one buffer.
const VERTEX_BYTES: u64 = std::mem::size_of::<crate::scene::DeformVertex>() as u64;
/// Bytes a vertex of the largest per-vertex buffers bound whole (world positions, normals).
const WHOLE_VERTEX_BYTES: u64 = 16;

/// Fails, naming the counts, when a scene's per-triangle or per-vertex buffers would exceed
/// what they may hold: two windows of one buffer for the corners and rest vertices, one
/// storage binding for the others (which are not split).
fn check_scene_fits(gpu: &Gpu, geometry: &Geometry) -> GpuResult<()> {
    let binding = gpu.max_storage_binding();
    let triangles = geometry.triangles.len() as u64;
    let vertices = geometry.vertices.len() as u64;
    for (what, count, bytes_each, limit) in [
        (
            "triangle",
            triangles,
            CORNER_BYTES,
            crate::kernel::windowed_max_bytes(gpu, CORNER_BYTES),
        ),
        ("triangle", triangles, WHOLE_TRIANGLE_BYTES, binding),
        (
            "vertex",
            vertices,
            VERTEX_BYTES,
            crate::kernel::windowed_max_bytes(gpu, VERTEX_BYTES),
        ),
        ("vertex", vertices, WHOLE_VERTEX_BYTES, binding),
    ] {
        let needed = count * bytes_each;
        if needed > limit {
            return Err(GpuError::SceneTooLarge {
                what,
                count,
                bytes_each,
                needed,
                limit,
                max_count: limit / bytes_each,
            });
        }
    }
    Ok(())
}

/// Plain-Rust references of the setup pass.
pub mod cpu {
    use glam::Vec3;

    use super::{TRIANGLE_DOUBLE_SIDED, TRIANGLE_VALID};
    use crate::reference::triangle_is_valid;
    use crate::scene::Triangle;

    /// The order-preserving u32 key of an f32 (`ordered_key` in `triangle_setup.wgsl`).
    pub fn f32_to_key(x: f32) -> u32 {
        let bits = x.to_bits();
        if bits & 0x8000_0000 != 0 {
            !bits
        } else {
            bits | 0x8000_0000
        }
    }

    /// The inverse of [`f32_to_key`].
    pub fn key_to_f32(key: u32) -> f32 {
        f32::from_bits(if key & 0x8000_0000 != 0 {
            key & 0x7fff_ffff
        } else {
            !key
        })
    }

    /// What the setup pass computes for every triangle.
    #[derive(Debug, Clone, PartialEq)]
    pub struct SetupOutput {
        /// World corners per triangle, all zero for an invalid one.
        pub corners: Vec<[Vec3; 3]>,
        /// Flag bits per triangle.
        pub flags: Vec<u32>,
        /// Min and max corner of the hittable triangles (`+inf`/`-inf` when none).
        pub scene_bounds: (Vec3, Vec3),
    }

    /// Triangle setup from world positions, mirroring the shader.
    pub fn setup_triangles(
        positions: &[Vec3],
        triangles: &[Triangle],
        material_double_sided: &[bool],
    ) -> SetupOutput {
        let mut out = SetupOutput {
            corners: Vec::with_capacity(triangles.len()),
            flags: Vec::with_capacity(triangles.len()),
            scene_bounds: (Vec3::INFINITY, Vec3::NEG_INFINITY),
        };
        for triangle in triangles {
            let corner = |k: usize| positions.get(triangle.indices[k] as usize).copied();
            let corners = match (corner(0), corner(1), corner(2)) {
                (Some(a), Some(b), Some(c)) => Some([a, b, c]),
                _ => None,
            };
            let double_sided = material_double_sided.get(triangle.material as usize);
            let valid = double_sided.is_some()
                && corners.is_some_and(|[a, b, c]| triangle_is_valid(a, b, c));
            let corners = match corners {
                Some(corners) if valid => corners,
                _ => [Vec3::ZERO; 3],
            };
            if valid {
                let (lo, hi) = &mut out.scene_bounds;
                for c in corners {
                    *lo = lo.min(c);
                    *hi = hi.max(c);
                }
            }
            out.flags.push(match (valid, double_sided) {
                (true, Some(true)) => TRIANGLE_VALID | TRIANGLE_DOUBLE_SIDED,
                (true, _) => TRIANGLE_VALID,
                (false, _) => 0,
            });
            out.corners.push(corners);
        }
        out
    }
}
