//! The LBVH build on the GPU (`lbvh_morton.wgsl`, the radix sort, `lbvh_tree.wgsl`,
//! `lbvh_bounds.wgsl`).

use super::{LbvhNode, KEY_BITS};
use crate::camera_grid::gpu::GridInputs;
use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::kernel::{BindGroupCache, Kernel};
use crate::primitives::RadixSort;

crate::gpu_struct! {
    /// Parameters of the build kernels (`shaders/shared/lbvh.wgsl`).
    pub struct LbvhParams {
        pub triangle_capacity: u32,
        /// Always 0: an opaque zero that keeps drivers from fusing multiply-adds.
        pub contraction_guard: u32,
        pub _pad0: u32,
        pub _pad1: u32,
    }
}

/// Buffers and the sort sized by the triangle capacity.
struct Storage {
    capacity: u32,
    morton_keys: wgpu::Buffer,
    sorted_triangles: wgpu::Buffer,
    nodes: wgpu::Buffer,
    parents: wgpu::Buffer,
    arrivals: wgpu::Buffer,
    sort: RadixSort,
}

impl Storage {
    fn new(gpu: &Gpu, capacity: u32) -> GpuResult<Self> {
        let n = u64::from(capacity.max(1));
        let nodes = 2 * n - 1;
        let none = wgpu::BufferUsages::empty();
        let node_bytes = std::mem::size_of::<LbvhNode>() as u64;
        Ok(Storage {
            capacity,
            morton_keys: gpu.storage_buffer("lbvh morton keys", 4 * n, none)?,
            sorted_triangles: gpu.storage_buffer("lbvh sorted triangles", 4 * n, none)?,
            nodes: gpu.storage_buffer("lbvh nodes", node_bytes * nodes, none)?,
            parents: gpu.storage_buffer("lbvh parents", 4 * nodes, none)?,
            arrivals: gpu.storage_buffer("lbvh arrivals", 4 * n, none)?,
            sort: RadixSort::new(gpu, capacity.max(1), KEY_BITS)?,
        })
    }
}

/// The stages of the build, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LbvhStage {
    /// Count against the capacity, centroid bounds, Morton codes (`lbvh_morton.wgsl`).
    MortonCodes,
    /// The radix sort of (code, triangle id).
    Sort,
    /// Karras's tree (`lbvh_tree.wgsl`).
    Tree,
    /// Bounds bottom-up (`lbvh_bounds.wgsl`).
    Bounds,
}

impl LbvhStage {
    /// Every stage, in the order they run.
    pub const ALL: [LbvhStage; 4] = [
        LbvhStage::MortonCodes,
        LbvhStage::Sort,
        LbvhStage::Tree,
        LbvhStage::Bounds,
    ];

    /// A short name, for tables.
    pub fn name(self) -> &'static str {
        match self {
            LbvhStage::MortonCodes => "codes",
            LbvhStage::Sort => "sort",
            LbvhStage::Tree => "tree",
            LbvhStage::Bounds => "bounds",
        }
    }
}

/// An LBVH over up to a capacity of triangles, rebuilt on the GPU by every
/// [`LbvhBuild::record`].
pub struct LbvhBuild {
    begin_build: Kernel,
    reduce_centroid_bounds: Kernel,
    morton_codes: Kernel,
    build_tree: Kernel,
    fit_bounds: Kernel,
    params: wgpu::Buffer,
    leaf_count: wgpu::Buffer,
    dispatch_args: wgpu::Buffer,
    overflow: wgpu::Buffer,
    centroid_bounds: wgpu::Buffer,
    storage: Storage,
    bind_groups: BindGroupCache,
}

impl LbvhBuild {
    /// Compiles the kernels and allocates room for `triangle_capacity` triangles.
    pub fn new(gpu: &Gpu, triangle_capacity: u32) -> GpuResult<Self> {
        let counts = wgpu::BufferUsages::INDIRECT;
        let morton = "lbvh_morton.wgsl";
        Ok(LbvhBuild {
            begin_build: Kernel::new(gpu, morton, "begin_build", &[])?,
            reduce_centroid_bounds: Kernel::new(gpu, morton, "reduce_centroid_bounds", &[])?,
            morton_codes: Kernel::new(gpu, morton, "morton_codes", &[])?,
            build_tree: Kernel::new(gpu, "lbvh_tree.wgsl", "build_tree", &[])?,
            fit_bounds: Kernel::new(gpu, "lbvh_bounds.wgsl", "fit_bounds", &[])?,
            params: gpu.uniform("lbvh params", &params(triangle_capacity)),
            leaf_count: gpu.storage_buffer("lbvh leaf count", 4, counts)?,
            dispatch_args: gpu.storage_buffer("lbvh dispatch", 12, counts)?,
            overflow: gpu.storage_buffer("lbvh overflow", 4, counts)?,
            centroid_bounds: gpu.storage_buffer("lbvh centroid bounds", 24, counts)?,
            storage: Storage::new(gpu, triangle_capacity)?,
            bind_groups: BindGroupCache::new(),
        })
    }

    /// The most triangles a frame may hold before it overflows.
    pub fn triangle_capacity(&self) -> u32 {
        self.storage.capacity
    }

    /// Records the build over `inputs` (its count in `inputs.triangle_count[0]`).
    pub fn record(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: GridInputs<'_>,
    ) -> GpuResult<()> {
        for stage in LbvhStage::ALL {
            self.record_stage(gpu, pass, inputs, stage)?;
        }
        Ok(())
    }

    /// Records one stage of the build; the stages, recorded in [`LbvhStage::ALL`]'s order
    /// (in one pass or in consecutive ones), are [`LbvhBuild::record`]. For timing them.
    pub fn record_stage(
        &self,
        gpu: &Gpu,
        pass: &mut wgpu::ComputePass<'_>,
        inputs: GridInputs<'_>,
        stage: LbvhStage,
    ) -> GpuResult<()> {
        let s = &self.storage;
        let key = [
            inputs.vertices,
            inputs.triangle_flags,
            inputs.triangle_count,
        ];
        self.bind_groups.with_groups(
            &key,
            || self.make_bind_groups(gpu, inputs),
            |groups| {
                let args = &self.dispatch_args;
                match stage {
                    LbvhStage::MortonCodes => {
                        self.begin_build.dispatch(pass, &groups[0], 1);
                        self.reduce_centroid_bounds
                            .dispatch_indirect(pass, &groups[1], args, 0);
                        self.morton_codes
                            .dispatch_indirect(pass, &groups[2], args, 0);
                    }
                    LbvhStage::Sort => s.sort.record(
                        gpu,
                        pass,
                        &s.morton_keys,
                        &s.sorted_triangles,
                        &self.leaf_count,
                    )?,
                    LbvhStage::Tree => self.build_tree.dispatch_indirect(pass, &groups[3], args, 0),
                    LbvhStage::Bounds => {
                        self.fit_bounds.dispatch_indirect(pass, &groups[4], args, 0)
                    }
                }
                Ok(())
            },
        )
    }

    fn make_bind_groups(
        &self,
        gpu: &Gpu,
        inputs: GridInputs<'_>,
    ) -> GpuResult<Vec<wgpu::BindGroup>> {
        let s = &self.storage;
        Ok(vec![
            self.begin_build.bind(
                gpu,
                &[
                    ("params", &self.params),
                    ("triangle_count", inputs.triangle_count),
                    ("leaf_count", &self.leaf_count),
                    ("dispatch_args", &self.dispatch_args),
                    ("overflow", &self.overflow),
                    ("centroid_bounds", &self.centroid_bounds),
                ],
            )?,
            self.reduce_centroid_bounds.bind(
                gpu,
                &[
                    ("params", &self.params),
                    ("leaf_count_in", &self.leaf_count),
                    ("triangle_vertices", inputs.vertices),
                    ("triangle_flags", inputs.triangle_flags),
                    ("centroid_bounds", &self.centroid_bounds),
                ],
            )?,
            self.morton_codes.bind(
                gpu,
                &[
                    ("params", &self.params),
                    ("leaf_count_in", &self.leaf_count),
                    ("triangle_vertices", inputs.vertices),
                    ("triangle_flags", inputs.triangle_flags),
                    ("centroid_bounds_in", &self.centroid_bounds),
                    ("morton_keys", &s.morton_keys),
                    ("sorted_triangles", &s.sorted_triangles),
                ],
            )?,
            self.build_tree.bind(
                gpu,
                &[
                    ("leaf_count", &self.leaf_count),
                    ("morton_keys", &s.morton_keys),
                    ("sorted_triangles", &s.sorted_triangles),
                    ("nodes", &s.nodes),
                    ("parents", &s.parents),
                    ("arrivals", &s.arrivals),
                ],
            )?,
            self.fit_bounds.bind(
                gpu,
                &[
                    ("leaf_count", &self.leaf_count),
                    ("triangle_vertices", inputs.vertices),
                    ("triangle_flags", inputs.triangle_flags),
                    ("parents", &s.parents),
                    ("node_words", &s.nodes),
                    ("arrivals", &s.arrivals),
                ],
            )?,
        ])
    }

    /// The triangle count of the last frame if it exceeded the capacity, else 0 (a readback:
    /// after the frame).
    pub fn read_overflow(&self, gpu: &Gpu) -> GpuResult<u32> {
        Ok(gpu.read_buffer::<u32>(&self.overflow, 1)?[0])
    }

    /// After a frame: if it overflowed, grows the capacity to what it needed (at least
    /// doubling), clears the overflow word and returns `true`; the caller redoes the frame.
    pub fn grow_if_overflowed(&mut self, gpu: &Gpu) -> GpuResult<bool> {
        let needed = self.read_overflow(gpu)?;
        self.grow_for(gpu, needed)
    }

    /// Grows the capacity to `needed` triangles (at least doubling) when it holds fewer,
    /// clearing the overflow word, and returns `true`; `needed` is the overflow word a frame
    /// read back, or a scene's triangle count to reserve for.
    pub fn grow_for(&mut self, gpu: &Gpu, needed: u32) -> GpuResult<bool> {
        if needed <= self.storage.capacity {
            return Ok(false);
        }
        // Nodes: 2 * 32 bytes per triangle, the largest per-triangle buffer.
        let limit = (gpu.max_storage_binding() / 64).min(u64::from(u32::MAX)) as u32;
        if u64::from(needed) > u64::from(limit) {
            return Err(GpuError::CapacityTooLarge {
                what: "lbvh nodes",
                requested: 64 * u64::from(needed),
                limit: gpu.max_storage_binding(),
            });
        }
        let capacity = needed.max(self.storage.capacity.saturating_mul(2).min(limit));
        self.storage = Storage::new(gpu, capacity)?;
        gpu.queue
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params(capacity)));
        gpu.queue.write_buffer(&self.overflow, 0, &[0; 4]);
        self.bind_groups = BindGroupCache::new();
        Ok(true)
    }

    /// The overflow word: the triangle count of a frame beyond the capacity (sticky).
    pub fn overflow_buffer(&self) -> &wgpu::Buffer {
        &self.overflow
    }

    /// Word 0: the triangles of the last frame (0 after an overflow).
    pub fn leaf_count(&self) -> &wgpu::Buffer {
        &self.leaf_count
    }

    /// `array<LbvhNode>`: `2n - 1` nodes (see [`LbvhNode`]).
    pub fn nodes(&self) -> &wgpu::Buffer {
        &self.storage.nodes
    }

    /// `array<u32>`: each node's parent ([`super::NO_PARENT`] for the root).
    pub fn parents(&self) -> &wgpu::Buffer {
        &self.storage.parents
    }

    /// `array<u32>`: the sorted Morton codes.
    pub fn morton_keys(&self) -> &wgpu::Buffer {
        &self.storage.morton_keys
    }

    /// `array<u32>`: the triangle ids in Morton order.
    pub fn sorted_triangles(&self) -> &wgpu::Buffer {
        &self.storage.sorted_triangles
    }

    /// Reads the tree of the last frame back (tests and tools): the sorted codes, the
    /// triangle ids in that order, the nodes and the parents.
    pub fn read_tree(&self, gpu: &Gpu) -> GpuResult<super::cpu::CpuLbvh> {
        let n = gpu.read_buffer::<u32>(&self.leaf_count, 1)?[0] as usize;
        let nodes = (2 * n).saturating_sub(1);
        Ok(super::cpu::CpuLbvh {
            keys: gpu.read_buffer(&self.storage.morton_keys, n)?,
            triangles: gpu.read_buffer(&self.storage.sorted_triangles, n)?,
            nodes: gpu.read_buffer(&self.storage.nodes, nodes)?,
            parents: gpu.read_buffer(&self.storage.parents, nodes)?,
        })
    }
}

fn params(triangle_capacity: u32) -> LbvhParams {
    LbvhParams {
        triangle_capacity,
        contraction_guard: 0,
        _pad0: 0,
        _pad1: 0,
    }
}
