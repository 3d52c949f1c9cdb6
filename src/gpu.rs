//! The headless GPU context.

use std::collections::HashMap;
use std::sync::Mutex;

use crate::error::{GpuError, GpuResult};
use crate::shader;

/// Workgroups per dispatch dimension guaranteed by WebGPU; larger counts fold into 2D.
pub const MAX_WORKGROUPS_PER_DIMENSION: u32 = 65535;

/// A device, its queue and what the adapter can do. Create one per process and share it.
pub struct Gpu {
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Name, backend and driver of the adapter.
    pub adapter_info: wgpu::AdapterInfo,
    /// The limits the device was created with (the adapter's own).
    pub limits: wgpu::Limits,
    /// The optional features that were enabled.
    pub features: wgpu::Features,
    modules: Mutex<HashMap<String, wgpu::ShaderModule>>,
}

/// Features gridrt uses where the device has them, and needs nowhere: timestamp queries time
/// passes on the GPU, subgroups select the subgroup scan kernels.
const OPTIONAL_FEATURES: wgpu::Features =
    wgpu::Features::TIMESTAMP_QUERY.union(wgpu::Features::SUBGROUP);

impl Gpu {
    /// Creates a headless device from any adapter.
    ///
    /// `WGPU_BACKEND` (for example `vulkan` or `gl`) restricts the backends, and
    /// `WGPU_ADAPTER_NAME` picks the first adapter whose name contains it (case-insensitive);
    /// otherwise the default high-performance adapter is taken.
    pub fn new() -> GpuResult<Gpu> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> GpuResult<Gpu> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
        let adapter = match std::env::var("WGPU_ADAPTER_NAME") {
            Ok(wanted) => {
                let adapters = instance.enumerate_adapters(backends).await;
                let needle = wanted.to_lowercase();
                let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
                adapters
                    .into_iter()
                    .find(|a| a.get_info().name.to_lowercase().contains(&needle))
                    .ok_or_else(|| GpuError::AdapterNotFound {
                        wanted,
                        available: if names.is_empty() {
                            "none".into()
                        } else {
                            names.join(", ")
                        },
                    })?
            }
            Err(_) => instance
                .request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::from_env()
                        .unwrap_or(wgpu::PowerPreference::HighPerformance),
                    ..Default::default()
                })
                .await
                .map_err(|_| GpuError::NoAdapter {
                    backends: format!("{backends:?}"),
                })?,
        };
        let adapter_info = adapter.get_info();
        let limits = adapter.limits();
        let features = adapter.features() & OPTIONAL_FEATURES;
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("gridrt"),
                required_features: features,
                required_limits: limits.clone(),
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await?;
        Ok(Gpu {
            device,
            queue,
            adapter_info,
            limits,
            features,
            modules: Mutex::new(HashMap::new()),
        })
    }

    /// Adopts a device and queue the application already has (an engine's, a windowed
    /// program's), after checking its limits against [`Gpu::required_limits`]. No feature is
    /// required; `TIMESTAMP_QUERY`, when the device has it, times passes on the GPU, and `SUBGROUP` selects the subgroup scan kernels. gridrt's
    /// buffers live on that device, so its frames can be used there without copies
    /// ([`crate::render::Renderer::outputs`]).
    pub fn from_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter_info: wgpu::AdapterInfo,
    ) -> GpuResult<Gpu> {
        let limits = device.limits();
        let required = Self::required_limits()?;
        // The limits the kernels' reflection raises, by name, read from both sides.
        type Read = fn(&wgpu::Limits) -> u32;
        let checked: [(&str, Read); 6] = [
            ("max_storage_buffers_per_shader_stage", |l| {
                l.max_storage_buffers_per_shader_stage
            }),
            ("max_compute_invocations_per_workgroup", |l| {
                l.max_compute_invocations_per_workgroup
            }),
            ("max_compute_workgroup_size_x", |l| {
                l.max_compute_workgroup_size_x
            }),
            ("max_compute_workgroup_size_y", |l| {
                l.max_compute_workgroup_size_y
            }),
            ("max_compute_workgroups_per_dimension", |l| {
                l.max_compute_workgroups_per_dimension
            }),
            ("max_compute_workgroup_storage_size", |l| {
                l.max_compute_workgroup_storage_size
            }),
        ];
        let missing: Vec<String> = checked
            .iter()
            .filter(|(_, read)| read(&limits) < read(&required))
            .map(|(name, read)| format!("{name} is {}, needs {}", read(&limits), read(&required)))
            .collect();
        if !missing.is_empty() {
            return Err(GpuError::UnsuitableDevice {
                missing: missing.join("; "),
            });
        }
        let features = device.features() & OPTIONAL_FEATURES;
        Ok(Gpu {
            device,
            queue,
            adapter_info,
            limits,
            features,
            modules: Mutex::new(HashMap::new()),
        })
    }

    /// The limits gridrt's kernels need, from naga's reflection of every stage shader (the
    /// most storage buffers one entry point binds, its largest workgroup) on top of WebGPU's
    /// defaults, which cover the rest (buffer sizes are checked as buffers are made).
    pub fn required_limits() -> GpuResult<wgpu::Limits> {
        let mut limits = wgpu::Limits {
            max_compute_invocations_per_workgroup: 256,
            ..Default::default()
        };
        for name in shader::stage_shaders() {
            let validated = shader::validate(name)?;
            let module = &validated.module;
            for (index, entry) in module.entry_points.iter().enumerate() {
                let uses = validated.info.get_entry_point(index);
                let storage = module
                    .global_variables
                    .iter()
                    .filter(|(handle, var)| {
                        !uses[*handle].is_empty()
                            && matches!(var.space, naga::AddressSpace::Storage { .. })
                    })
                    .count() as u32;
                limits.max_storage_buffers_per_shader_stage =
                    limits.max_storage_buffers_per_shader_stage.max(storage);
                let [x, y, z] = entry.workgroup_size;
                limits.max_compute_invocations_per_workgroup =
                    limits.max_compute_invocations_per_workgroup.max(x * y * z);
                limits.max_compute_workgroup_size_x = limits.max_compute_workgroup_size_x.max(x);
                limits.max_compute_workgroup_size_y = limits.max_compute_workgroup_size_y.max(y);
            }
        }
        Ok(limits)
    }

    /// Whether passes can be timed on the GPU with timestamp queries.
    pub fn supports_timestamps(&self) -> bool {
        self.features.contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Whether the device runs subgroup operations (`wgpu::Features::SUBGROUP`), which the
    /// subgroup scan kernels need (`primitives::ScanKernels::Subgroup`).
    pub fn supports_subgroups(&self) -> bool {
        self.features.contains(wgpu::Features::SUBGROUP)
    }

    /// The largest buffer one storage binding may hold, in bytes.
    pub fn max_storage_binding(&self) -> u64 {
        self.limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
    }

    /// A one-line description of the adapter.
    pub fn describe(&self) -> String {
        let i = &self.adapter_info;
        format!(
            "{} ({:?}, {:?}, driver {} {})",
            i.name, i.backend, i.device_type, i.driver, i.driver_info
        )
    }

    /// The compiled module of a stage shader, composed and validated once per device.
    pub(crate) fn shader_module(&self, name: &str) -> GpuResult<wgpu::ShaderModule> {
        let mut modules = self.modules.lock().expect("shader cache poisoned");
        if let Some(module) = modules.get(name) {
            return Ok(module.clone());
        }
        let validated = shader::validate(name)?;
        let module = self.checked(&format!("compiling {name}"), || {
            self.device
                .create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(name),
                    source: wgpu::ShaderSource::Wgsl(validated.source.into()),
                })
        })?;
        modules.insert(name.to_string(), module.clone());
        Ok(module)
    }

    /// Runs `f` inside a validation and out-of-memory error scope and turns a wgpu error into
    /// a typed one, instead of wgpu's default panic.
    pub fn checked<T>(&self, context: &str, f: impl FnOnce() -> T) -> GpuResult<T> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let errors = [
            pollster::block_on(validation.pop()),
            pollster::block_on(oom.pop()),
        ];
        match errors.into_iter().flatten().next() {
            Some(error) => Err(GpuError::Device {
                context: context.to_string(),
                message: error.to_string(),
            }),
            None => Ok(value),
        }
    }

    /// A storage buffer of `size` bytes (rounded up to 4, at least 4) with copy usages; at most
    /// what one storage binding may hold.
    pub fn storage_buffer(
        &self,
        label: &str,
        size: u64,
        extra: wgpu::BufferUsages,
    ) -> GpuResult<wgpu::Buffer> {
        self.storage_buffer_within(label, size, extra, self.max_storage_binding())
    }

    /// [`Gpu::storage_buffer`] of at most `limit` bytes (a buffer bound in windows,
    /// [`crate::kernel::WINDOWED`], may exceed one binding).
    pub fn storage_buffer_within(
        &self,
        label: &str,
        size: u64,
        extra: wgpu::BufferUsages,
        limit: u64,
    ) -> GpuResult<wgpu::Buffer> {
        let size = size.max(4).next_multiple_of(4);
        if size > limit {
            return Err(GpuError::CapacityTooLarge {
                what: "storage buffer",
                requested: size,
                limit,
            });
        }
        self.checked(&format!("allocating {label} ({size} bytes)"), || {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE
                    | wgpu::BufferUsages::COPY_SRC
                    | wgpu::BufferUsages::COPY_DST
                    | extra,
                mapped_at_creation: false,
            })
        })
    }

    /// A storage buffer holding `data`.
    pub fn upload<T: bytemuck::Pod>(
        &self,
        label: &str,
        data: &[T],
        extra: wgpu::BufferUsages,
    ) -> GpuResult<wgpu::Buffer> {
        let bytes: &[u8] = bytemuck::cast_slice(data);
        let buffer = self.storage_buffer(label, bytes.len() as u64, extra)?;
        if !bytes.is_empty() {
            self.queue.write_buffer(&buffer, 0, bytes);
        }
        Ok(buffer)
    }

    /// A uniform buffer holding one GPU struct.
    pub fn uniform<T: bytemuck::Pod>(&self, label: &str, value: &T) -> wgpu::Buffer {
        use wgpu::util::DeviceExt;
        self.device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytemuck::bytes_of(value),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
    }

    /// Submits an encoder and blocks until the GPU has finished it.
    pub fn submit_and_wait(&self, encoder: wgpu::CommandEncoder) -> GpuResult<()> {
        let index = self.submit(encoder)?;
        self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: None,
        })?;
        Ok(())
    }

    /// Submits an encoder without waiting; wait on the index it returns.
    pub fn submit(&self, encoder: wgpu::CommandEncoder) -> GpuResult<wgpu::SubmissionIndex> {
        // Recording errors surface at finish and submit: catch them as typed errors.
        self.checked("submitting GPU work", || {
            self.queue.submit([encoder.finish()])
        })
    }

    /// A new command encoder.
    pub fn encoder(&self, label: &str) -> wgpu::CommandEncoder {
        self.device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
    }

    /// Copies `count` elements of `T` from the start of `buffer` back to the CPU and waits.
    /// For tests, tools and end-of-frame statistics, never inside a frame.
    pub fn read_buffer<T: bytemuck::Pod>(
        &self,
        buffer: &wgpu::Buffer,
        count: usize,
    ) -> GpuResult<Vec<T>> {
        let bytes = (count * std::mem::size_of::<T>()) as u64;
        if bytes == 0 {
            return Ok(Vec::new());
        }
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: bytes.next_multiple_of(4),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self.encoder("readback");
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, bytes.next_multiple_of(4));
        self.submit_and_wait(encoder)?;
        self.read_mapped(&staging, "reading back a buffer", |view| {
            bytemuck::cast_slice::<u8, T>(&view[..bytes as usize]).to_vec()
        })
    }

    /// Maps a `MAP_READ` buffer whose copies were submitted, waits, lets `read` see its bytes
    /// and unmaps it again.
    pub fn read_mapped<R>(
        &self,
        staging: &wgpu::Buffer,
        context: &str,
        read: impl FnOnce(&[u8]) -> R,
    ) -> GpuResult<R> {
        self.read_mapped_after(staging, None, context, read)
    }

    /// [`Gpu::read_mapped`] waiting only for `submission` (the last one that wrote `staging`;
    /// `None`: all), so later submissions keep the GPU busy meanwhile.
    pub fn read_mapped_after<R>(
        &self,
        staging: &wgpu::Buffer,
        submission: Option<wgpu::SubmissionIndex>,
        context: &str,
        read: impl FnOnce(&[u8]) -> R,
    ) -> GpuResult<R> {
        let (sender, receiver) = std::sync::mpsc::channel();
        staging.map_async(wgpu::MapMode::Read, .., move |result| {
            let _ = sender.send(result);
        });
        self.device.poll(wgpu::PollType::Wait {
            submission_index: submission,
            timeout: None,
        })?;
        receiver.recv().expect("map callback runs during poll")?;
        let result = {
            let view = staging.get_mapped_range(..).map_err(|e| GpuError::Device {
                context: context.to_string(),
                message: e.to_string(),
            })?;
            read(&view)
        };
        staging.unmap();
        Ok(result)
    }
}

/// Workgroup counts for `workgroups` groups, folded into 2D beyond 65535 (x * y >= workgroups;
/// shaders skip the excess by their linear workgroup id), for up to 65535² workgroups.
/// Mirrors `fold_dispatch` in
/// `shaders/shared/dispatch.wgsl`.
pub fn fold_dispatch(workgroups: u32) -> [u32; 3] {
    if workgroups <= MAX_WORKGROUPS_PER_DIMENSION {
        return [workgroups, 1, 1];
    }
    let y = workgroups.div_ceil(MAX_WORKGROUPS_PER_DIMENSION);
    [workgroups.div_ceil(y), y, 1]
}
