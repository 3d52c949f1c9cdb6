//! Compute kernels whose binding layout is read from the WGSL itself.
//!
//! The shader is the one source of truth for a binding layout: naga reflects which
//! `@group(0) @binding(n)` globals an entry point uses and how (uniform, read-only or
//! read-write storage), the bind group layout is built from that, and Rust binds buffers by the
//! WGSL variable names, checked when the bind group is made.

use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;
use crate::shader;

/// How an entry point uses a buffer binding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    StorageRead,
    /// `var<storage, read_write>`.
    StorageReadWrite,
}

/// One buffer binding of an entry point.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BindingSlot {
    /// The WGSL variable name.
    pub name: String,
    /// Its `@binding` index (group 0).
    pub binding: u32,
    /// How it is used.
    pub kind: BindingKind,
}

/// The bindings and workgroup size of an entry point, by naga reflection (no GPU needed).
pub fn reflect(
    validated: &shader::ValidatedShader,
    shader_name: &str,
    entry: &str,
) -> GpuResult<(Vec<BindingSlot>, [u32; 3])> {
    let kernel = format!("{shader_name}:{entry}");
    let module = &validated.module;
    let (index, entry_point) = module
        .entry_points
        .iter()
        .enumerate()
        .find(|(_, ep)| ep.name == entry)
        .ok_or_else(|| GpuError::Binding {
            kernel: kernel.clone(),
            message: "no such entry point".into(),
        })?;
    let uses = validated.info.get_entry_point(index);
    let mut slots = Vec::new();
    for (handle, var) in module.global_variables.iter() {
        let Some(binding) = &var.binding else {
            continue;
        };
        if uses[handle].is_empty() {
            continue;
        }
        let name = var.name.clone().unwrap_or_default();
        if binding.group != 0 {
            return Err(GpuError::Binding {
                kernel,
                message: format!("{name}: only @group(0) is supported"),
            });
        }
        let kind = match var.space {
            naga::AddressSpace::Uniform => BindingKind::Uniform,
            naga::AddressSpace::Storage { access } => {
                if access.contains(naga::StorageAccess::STORE) {
                    BindingKind::StorageReadWrite
                } else {
                    BindingKind::StorageRead
                }
            }
            other => {
                return Err(GpuError::Binding {
                    kernel,
                    message: format!("{name}: unsupported address space {other:?}"),
                })
            }
        };
        slots.push(BindingSlot {
            name,
            binding: binding.binding,
            kind,
        });
    }
    slots.sort_by_key(|s| s.binding);
    Ok((slots, entry_point.workgroup_size))
}

/// A buffer that may be larger than one storage binding, bound as two windows of it: the
/// first window holds as many whole elements as one binding can, at an offset the device
/// accepts for the second, which holds the rest. Shaders read such a buffer through one
/// accessor in `shaders/shared/` that picks the window by `arrayLength` of the first.
pub struct WindowedBinding {
    /// The WGSL name of the first window, under which the buffer is given to [`Kernel::bind`].
    pub first: &'static str,
    /// The WGSL name of the second window.
    pub second: &'static str,
    /// Bytes an element (the array's stride).
    pub element_bytes: u64,
}

/// The windowed buffers and their accessors.
pub const WINDOWED: [WindowedBinding; 2] = [
    // `shared/triangle_corners.wgsl`: three vec4 corners per triangle.
    WindowedBinding {
        first: "triangle_vertices",
        second: "triangle_vertices_high",
        element_bytes: 48,
    },
    // `shared/rest_vertices.wgsl`: one `DeformVertex` per vertex.
    WindowedBinding {
        first: "rest_vertices",
        second: "rest_vertices_high",
        element_bytes: 80,
    },
];

/// Where a window may end: whole elements of `element_bytes`, at an offset a storage binding
/// may start at.
fn window_step(gpu: &Gpu, element_bytes: u64) -> u64 {
    let alignment = u64::from(gpu.limits.min_storage_buffer_offset_alignment).max(1);
    let (mut a, mut b) = (element_bytes, alignment);
    while b != 0 {
        (a, b) = (b, a % b);
    }
    element_bytes / a * alignment
}

/// The size of the first window of a windowed buffer of `size` bytes: as large as one binding
/// allows, leaving at least one element to the second window so both are non-empty and
/// disjoint (0: `size` is below [`windowed_min_bytes`]).
pub fn first_window(gpu: &Gpu, size: u64, element_bytes: u64) -> u64 {
    let step = window_step(gpu, element_bytes);
    let most = gpu.max_storage_binding() / step * step;
    (size.saturating_sub(element_bytes) / step * step).min(most)
}

/// The smallest buffer that splits into two windows.
pub fn windowed_min_bytes(gpu: &Gpu, element_bytes: u64) -> u64 {
    window_step(gpu, element_bytes) + element_bytes
}

/// The largest buffer that splits into two windows: a full first window and a second of one
/// binding's size, within the device's largest buffer.
pub fn windowed_max_bytes(gpu: &Gpu, element_bytes: u64) -> u64 {
    let step = window_step(gpu, element_bytes);
    let binding = gpu.max_storage_binding();
    (binding / step * step + binding / element_bytes * element_bytes)
        .min(gpu.limits.max_buffer_size / element_bytes * element_bytes)
}

/// The `override` of the windowed accessors (`shared/triangle_corners.wgsl`,
/// `shared/rest_vertices.wgsl`) that compiles their second-window branch away when false: a
/// kernel declaring it runs a pipeline with it false until it is first bound to a buffer that
/// one binding cannot hold, and with it true from then on.
pub const WINDOWS_SPLIT: &str = "WINDOWS_SPLIT";

/// A compute pipeline plus the reflected layout of its bindings.
pub struct Kernel {
    name: String,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    slots: Vec<BindingSlot>,
    workgroup_size: [u32; 3],
    /// What building the [`WINDOWS_SPLIT`] pipeline takes, when the shader declares it.
    split: Option<SplitPipeline>,
}

/// The second pipeline of a kernel reading corners, built when first needed.
struct SplitPipeline {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    entry: String,
    constants: Vec<(String, f64)>,
    pipeline: std::sync::OnceLock<wgpu::ComputePipeline>,
}

impl Kernel {
    /// Builds `entry` of the stage shader `shader` (a path under `shaders/`), with values for
    /// its `override` constants.
    pub fn new(gpu: &Gpu, shader: &str, entry: &str, constants: &[(&str, f64)]) -> GpuResult<Self> {
        let name = format!("{shader}:{entry}");
        let validated = shader::validate(shader)?;
        let (slots, workgroup_size) = reflect(&validated, shader, entry)?;
        let module = gpu.shader_module(shader)?;
        let entries: Vec<wgpu::BindGroupLayoutEntry> = slots
            .iter()
            .map(|slot| wgpu::BindGroupLayoutEntry {
                binding: slot.binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match slot.kind {
                        BindingKind::Uniform => wgpu::BufferBindingType::Uniform,
                        BindingKind::StorageRead => {
                            wgpu::BufferBindingType::Storage { read_only: true }
                        }
                        BindingKind::StorageReadWrite => {
                            wgpu::BufferBindingType::Storage { read_only: false }
                        }
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        let splits = validated
            .module
            .overrides
            .iter()
            .any(|(_, o)| o.name.as_deref() == Some(WINDOWS_SPLIT));
        let mut constants: Vec<(String, f64)> =
            constants.iter().map(|(k, v)| (k.to_string(), *v)).collect();
        let (pipeline, layout, pipeline_layout) =
            gpu.checked(&format!("creating kernel {name}"), || {
                let layout =
                    gpu.device
                        .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                            label: Some(&name),
                            entries: &entries,
                        });
                let pipeline_layout =
                    gpu.device
                        .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                            label: Some(&name),
                            bind_group_layouts: &[Some(&layout)],
                            immediate_size: 0,
                        });
                let mut fitting = constants.clone();
                if splits {
                    fitting.push((WINDOWS_SPLIT.to_string(), 0.0));
                }
                let pipeline =
                    create_pipeline(gpu, &name, &pipeline_layout, &module, entry, &fitting);
                (pipeline, layout, pipeline_layout)
            })?;
        let split = splits.then(|| {
            constants.push((WINDOWS_SPLIT.to_string(), 1.0));
            SplitPipeline {
                module,
                layout: pipeline_layout,
                entry: entry.to_string(),
                constants,
                pipeline: std::sync::OnceLock::new(),
            }
        });
        Ok(Kernel {
            name,
            pipeline,
            layout,
            slots,
            workgroup_size,
            split,
        })
    }

    /// The pipeline dispatches run: the [`WINDOWS_SPLIT`] one once it was needed.
    fn pipeline(&self) -> &wgpu::ComputePipeline {
        self.split
            .as_ref()
            .and_then(|s| s.pipeline.get())
            .unwrap_or(&self.pipeline)
    }

    /// Switches to the [`WINDOWS_SPLIT`] pipeline for good (bind groups made before may
    /// still be dispatched, and it reads them correctly too).
    fn use_split_pipeline(&self, gpu: &Gpu) -> GpuResult<()> {
        let Some(split) = &self.split else {
            return Ok(());
        };
        if split.pipeline.get().is_none() {
            let pipeline =
                gpu.checked(&format!("creating kernel {} (split)", self.name), || {
                    create_pipeline(
                        gpu,
                        &self.name,
                        &split.layout,
                        &split.module,
                        &split.entry,
                        &split.constants,
                    )
                })?;
            let _ = split.pipeline.set(pipeline);
        }
        Ok(())
    }

    /// `shader:entry_point`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The reflected bindings.
    pub fn slots(&self) -> &[BindingSlot] {
        &self.slots
    }

    /// The entry point's `@workgroup_size`.
    pub fn workgroup_size(&self) -> [u32; 3] {
        self.workgroup_size
    }

    /// A bind group from those of `all` that the entry point uses (the WGSL names its
    /// bindings), for callers that keep one list for several kernels.
    pub fn bind_used(
        &self,
        gpu: &Gpu,
        all: &[(&str, &wgpu::Buffer)],
    ) -> GpuResult<wgpu::BindGroup> {
        let used: Vec<(&str, &wgpu::Buffer)> = all
            .iter()
            .filter(|(name, _)| self.slots.iter().any(|s| s.name == *name))
            .copied()
            .collect();
        self.bind(gpu, &used)
    }

    /// A bind group from buffers named as in the WGSL. Every binding the entry point uses must
    /// be given exactly once, and no other; a [`WINDOWED`] buffer is given once, under its
    /// first window's name, and bound as both windows when the entry point declares the
    /// second.
    pub fn bind(&self, gpu: &Gpu, buffers: &[(&str, &wgpu::Buffer)]) -> GpuResult<wgpu::BindGroup> {
        let error = |message: String| GpuError::Binding {
            kernel: self.name.clone(),
            message,
        };
        let uses = |name: &str| self.slots.iter().any(|s| s.name == name);
        for (i, (name, _)) in buffers.iter().enumerate() {
            if !uses(name) || WINDOWED.iter().any(|w| w.second == *name) {
                let known: Vec<&str> = self.slots.iter().map(|s| s.name.as_str()).collect();
                return Err(error(format!(
                    "no binding named {name:?} (it uses: {})",
                    known.join(", ")
                )));
            }
            if buffers[..i].iter().any(|(other, _)| other == name) {
                return Err(error(format!("binding {name:?} given twice")));
            }
        }
        let mut entries = Vec::with_capacity(self.slots.len());
        for slot in &self.slots {
            let windowed = WINDOWED
                .iter()
                .find(|w| (w.first == slot.name || w.second == slot.name) && uses(w.second));
            let given = windowed.map_or(slot.name.as_str(), |w| w.first);
            let (_, buffer) = buffers
                .iter()
                .find(|(name, _)| *name == given)
                .ok_or_else(|| error(format!("binding {given:?} not given")))?;
            let resource = match windowed {
                None => buffer.as_entire_binding(),
                Some(w) => {
                    let size = buffer.size();
                    let read_only = self
                        .slots
                        .iter()
                        .filter(|s| s.name == w.first || s.name == w.second)
                        .all(|s| s.kind == BindingKind::StorageRead);
                    // Element i lies at byte i * element_bytes whatever the split, so kernels
                    // binding one buffer with different windows agree on it.
                    let (first, second) = if read_only && size <= gpu.max_storage_binding() {
                        // One binding holds it all; the second window, never read, aliases
                        // the first element.
                        ((0, size), (0, w.element_bytes.min(size)))
                    } else {
                        let first = first_window(gpu, size, w.element_bytes);
                        if first == 0 || size - first > gpu.max_storage_binding() {
                            return Err(error(format!(
                                "{given}: a buffer of {size} bytes does not split into two \
                                 windows (it needs {} to {} bytes)",
                                windowed_min_bytes(gpu, w.element_bytes),
                                windowed_max_bytes(gpu, w.element_bytes)
                            )));
                        }
                        self.use_split_pipeline(gpu)?;
                        ((0, first), (first, size - first))
                    };
                    let (offset, size) = if slot.name == w.first { first } else { second };
                    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer,
                        offset,
                        size: std::num::NonZeroU64::new(size),
                    })
                }
            };
            entries.push(wgpu::BindGroupEntry {
                binding: slot.binding,
                resource,
            });
        }
        gpu.checked(&format!("binding {}", self.name), || {
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&self.name),
                layout: &self.layout,
                entries: &entries,
            })
        })
    }

    /// Records a dispatch of `workgroups` groups (folded into 2D beyond 65535).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        workgroups: u32,
    ) {
        let [x, y, z] = crate::gpu::fold_dispatch(workgroups);
        pass.set_pipeline(self.pipeline());
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(x, y, z);
    }

    /// Records a dispatch of an explicit workgroup grid (each dimension at most 65535).
    pub fn dispatch_grid(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        [x, y, z]: [u32; 3],
    ) {
        pass.set_pipeline(self.pipeline());
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups(x, y, z);
    }

    /// Records a dispatch whose workgroup counts (three u32) are read from `args` at `offset`.
    pub fn dispatch_indirect(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        args: &wgpu::Buffer,
        offset: u64,
    ) {
        pass.set_pipeline(self.pipeline());
        pass.set_bind_group(0, group, &[]);
        pass.dispatch_workgroups_indirect(args, offset);
    }
}

fn create_pipeline(
    gpu: &Gpu,
    name: &str,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
    constants: &[(String, f64)],
) -> wgpu::ComputePipeline {
    let constants: Vec<(&str, f64)> = constants.iter().map(|(k, v)| (k.as_str(), *v)).collect();
    gpu.device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(name),
            layout: Some(layout),
            module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &constants,
                zero_initialize_workgroup_memory: false,
            },
            cache: None,
        })
}

/// The bind groups of a kernel user's last call, reused while it is called with the same
/// caller buffers, so that a frame repeating the same calls creates no GPU objects.
pub(crate) struct BindGroupCache {
    cached: std::sync::Mutex<Option<(Vec<wgpu::Buffer>, Vec<wgpu::BindGroup>)>>,
}

impl BindGroupCache {
    pub(crate) fn new() -> Self {
        BindGroupCache {
            cached: std::sync::Mutex::new(None),
        }
    }

    /// Runs `record` with the bind groups for the caller buffers `key`, made by `make` when
    /// they differ from the last call's.
    pub(crate) fn with_groups<R>(
        &self,
        key: &[&wgpu::Buffer],
        make: impl FnOnce() -> GpuResult<Vec<wgpu::BindGroup>>,
        record: impl FnOnce(&[wgpu::BindGroup]) -> GpuResult<R>,
    ) -> GpuResult<R> {
        let mut cached = self.cached.lock().expect("bind group cache poisoned");
        let same = matches!(&*cached, Some((k, _))
            if k.len() == key.len() && k.iter().zip(key).all(|(a, b)| a == *b));
        if !same {
            let groups = make()?;
            *cached = Some((key.iter().map(|b| (*b).clone()).collect(), groups));
        }
        record(&cached.as_ref().expect("filled above").1)
    }
}
