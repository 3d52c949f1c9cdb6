//! Per-pass GPU timing with timestamp queries, where the adapter has them.

use crate::error::{GpuError, GpuResult};
use crate::gpu::Gpu;

/// Times compute passes: each pass opened through [`PassTimer::begin_pass`] writes a timestamp
/// at its start and end. Without `TIMESTAMP_QUERY` the passes run untimed and
/// [`PassTimer::read`] returns `None`: callers then time whole submissions on the CPU.
pub struct PassTimer {
    queries: Option<TimestampQueries>,
    max_passes: u32,
    labels: Vec<String>,
}

/// The query set, where it resolves to, and a persistent buffer to read it back through, so
/// timing a frame allocates nothing.
struct TimestampQueries {
    set: wgpu::QuerySet,
    resolved: wgpu::Buffer,
    readback: wgpu::Buffer,
}

impl PassTimer {
    /// A timer for up to `max_passes` passes per submission (at least one).
    pub fn new(gpu: &Gpu, max_passes: u32) -> Self {
        let max_passes = max_passes.max(1);
        let queries = gpu.supports_timestamps().then(|| {
            let set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2 * max_passes,
            });
            let buffer = |label, usage| {
                gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: 16 * u64::from(max_passes),
                    usage,
                    mapped_at_creation: false,
                })
            };
            TimestampQueries {
                set,
                resolved: buffer(
                    "pass timestamps resolved",
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                ),
                readback: buffer(
                    "pass timestamps readback",
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                ),
            }
        });
        PassTimer {
            queries,
            max_passes,
            labels: Vec::new(),
        }
    }

    /// Whether passes are timed on the GPU.
    pub fn is_gpu_timed(&self) -> bool {
        self.queries.is_some()
    }

    /// Forgets the passes begun so far (call before recording a new submission).
    pub fn reset(&mut self) {
        self.labels.clear();
    }

    /// Opens a compute pass named `label`, timed when timestamps are available.
    pub fn begin_pass<'e>(
        &mut self,
        encoder: &'e mut wgpu::CommandEncoder,
        label: &str,
    ) -> GpuResult<wgpu::ComputePass<'e>> {
        let index = self.labels.len() as u32;
        if self.queries.is_some() && index >= self.max_passes {
            return Err(GpuError::InvalidArgument(format!(
                "pass {label:?} is beyond the timer's {} passes",
                self.max_passes
            )));
        }
        self.labels.push(label.to_string());
        let timestamp_writes = self
            .queries
            .as_ref()
            .map(|q| wgpu::ComputePassTimestampWrites {
                query_set: &q.set,
                beginning_of_pass_write_index: Some(2 * index),
                end_of_pass_write_index: Some(2 * index + 1),
            });
        Ok(encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes,
        }))
    }

    /// Resolves the timestamps of the passes begun so far and copies them out for
    /// [`PassTimer::read`]; record after the last pass.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        if let Some(q) = &self.queries {
            let count = 2 * self.labels.len() as u32;
            if count > 0 {
                encoder.resolve_query_set(&q.set, 0..count, &q.resolved, 0);
                encoder.copy_buffer_to_buffer(&q.resolved, 0, &q.readback, 0, 8 * u64::from(count));
            }
        }
    }

    /// Bytes [`PassTimer::resolve_to`] copies for `passes` passes: two u64 ticks each.
    pub fn resolved_bytes(passes: usize) -> u64 {
        16 * passes as u64
    }

    /// Like [`PassTimer::resolve`], but copies the ticks to `destination` at `offset` (a
    /// frame's own readback, so frames in flight together keep their own timings) and hands
    /// back the labels of the passes begun, for [`PassTimer::milliseconds`]. Empty without
    /// timestamp support.
    pub fn resolve_to(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        destination: &wgpu::Buffer,
        offset: u64,
    ) -> Vec<String> {
        let labels = std::mem::take(&mut self.labels);
        match &self.queries {
            Some(q) if !labels.is_empty() => {
                let count = 2 * labels.len() as u32;
                encoder.resolve_query_set(&q.set, 0..count, &q.resolved, 0);
                encoder.copy_buffer_to_buffer(
                    &q.resolved,
                    0,
                    destination,
                    offset,
                    8 * u64::from(count),
                );
                labels
            }
            _ => Vec::new(),
        }
    }

    /// Milliseconds per pass from the ticks [`PassTimer::resolve_to`] copied (`ticks` holds
    /// at least two per label).
    pub fn milliseconds(gpu: &Gpu, labels: Vec<String>, ticks: &[u64]) -> Vec<(String, f64)> {
        let period_ns = f64::from(gpu.queue.get_timestamp_period());
        labels
            .into_iter()
            .zip(ticks.chunks_exact(2))
            .map(|(label, t)| (label, t[1].saturating_sub(t[0]) as f64 * period_ns * 1e-6))
            .collect()
    }

    /// After the submission finished: milliseconds per pass, in the order begun, and a reset
    /// for the next submission. `None` without timestamp support.
    pub fn read(&mut self, gpu: &Gpu) -> GpuResult<Option<Vec<(String, f64)>>> {
        let labels = std::mem::take(&mut self.labels);
        let Some(q) = &self.queries else {
            return Ok(None);
        };
        if labels.is_empty() {
            return Ok(Some(Vec::new()));
        }
        let ticks: Vec<u64> = gpu.read_mapped(&q.readback, "reading pass timestamps", |view| {
            bytemuck::pod_collect_to_vec(&view[..16 * labels.len()])
        })?;
        let period_ns = f64::from(gpu.queue.get_timestamp_period());
        Ok(Some(
            labels
                .into_iter()
                .zip(ticks.chunks_exact(2))
                .map(|(label, t)| (label, t[1].saturating_sub(t[0]) as f64 * period_ns * 1e-6))
                .collect(),
        ))
    }
}
