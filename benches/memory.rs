//! `cargo bench --bench memory [-- CASE...]`: resident memory (RSS, Linux `/proc`) of the
//! process over many frames, per case, as the growth per frame after a warm-up, to tell a
//! leak of ours from one below us. Cases, from the whole renderer down to single wgpu calls:
//!
//! - `frames`: `Renderer::render` of the built-in scene, everything read back;
//! - `frames-no-readback`: the same with `Readback::NONE` (counters and timings still mapped);
//! - `frames-fixed-time`: `frames` at one scene time (no per-time uploads);
//! - `frames-untimed`: `frames` on a device made without `TIMESTAMP_QUERY` (no pass timers);
//! - `submit`: an empty command buffer through `Gpu::submit` (error scope) and a wait;
//! - `raw-submit`: an empty command buffer through `wgpu::Queue::submit` and a wait;
//! - `compute-pass`: an empty compute pass, submitted and waited for;
//! - `timestamps`: a compute pass writing two timestamps, resolved and copied (as `PassTimer`);
//! - `map`: a copy into one reused `MAP_READ` buffer, mapped and unmapped (the readback);
//! - `write-buffer`: `Queue::write_buffer` of 4 KiB into one reused buffer, submitted;
//! - `dispatch`: one compute dispatch with a bind group made once;
//! - `bind-group`: the same dispatch with a bind group made for every frame (and dropped);
//! - `indirect`: the same dispatch (bind group made once) through `dispatch_workgroups_indirect`.
//!
//! `GRIDRT_BENCH_FRAMES` (default 500) frames per case, `GRIDRT_BENCH_SIZE` (default 64)
//! pixels a side for the frame cases.

use gridrt::render::{Readback, RenderOptions, Renderer};
use gridrt::scene::Scene;
use gridrt::Gpu;

fn env_or(name: &str, default: u32) -> u32 {
    std::env::var(name)
        .ok()
        .map(|v| v.parse().expect("a whole number"))
        .unwrap_or(default)
}

/// Resident set size in KiB (`/proc/self/statm`, pages of 4 KiB).
fn rss_kib() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").expect("Linux /proc");
    let pages: u64 = statm
        .split_whitespace()
        .nth(1)
        .and_then(|v| v.parse().ok())
        .expect("statm's resident field");
    pages * 4
}

fn wait(gpu: &Gpu, index: wgpu::SubmissionIndex) {
    gpu.device
        .poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: None,
        })
        .expect("poll");
}

/// Runs `frame` `frames` times, printing RSS every tenth of the run; returns KiB a frame
/// over the second half.
fn measure(name: &str, frames: u32, mut frame: impl FnMut(u32)) -> f64 {
    let mut samples = Vec::new();
    for i in 0..frames {
        frame(i);
        if (i + 1) % (frames / 10).max(1) == 0 {
            samples.push((i + 1, rss_kib()));
        }
    }
    let half = samples.len() / 2;
    let (f0, r0) = samples[half.saturating_sub(1)];
    let (f1, r1) = *samples.last().expect("samples");
    let per_frame = (r1 as f64 - r0 as f64) / f64::from((f1 - f0).max(1));
    let trace: Vec<String> = samples
        .iter()
        .map(|(f, r)| format!("{f}:{}", r / 1024))
        .collect();
    println!(
        "| {name} | {frames} | {} | {} | {per_frame:.1} |",
        samples[0].1 / 1024,
        r1 / 1024
    );
    eprintln!("{name}: RSS MiB by frame {}", trace.join(" "));
    per_frame
}

/// A device on `gpu`'s adapter with the same limits and no optional features.
fn untimed_gpu(gpu: &Gpu) -> Gpu {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
    let adapter = pollster::block_on(instance.enumerate_adapters(backends))
        .into_iter()
        .find(|a| a.get_info() == gpu.adapter_info)
        .expect("the adapter again");
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("untimed"),
        required_limits: gpu.limits.clone(),
        ..Default::default()
    }))
    .expect("a device");
    Gpu::from_device(device, queue, adapter.get_info()).expect("an adopted device")
}

fn main() {
    let gpu = Gpu::new().expect("a GPU adapter");
    eprintln!("adapter: {}", gpu.describe());
    let frames = env_or("GRIDRT_BENCH_FRAMES", 500);
    let size = env_or("GRIDRT_BENCH_SIZE", 64);
    let all = [
        "frames",
        "frames-no-readback",
        "frames-fixed-time",
        "frames-untimed",
        "submit",
        "raw-submit",
        "compute-pass",
        "timestamps",
        "map",
        "write-buffer",
        "dispatch",
        "bind-group",
        "indirect",
    ];
    let wanted: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let cases: Vec<&str> = if wanted.is_empty() {
        all.to_vec()
    } else {
        all.into_iter()
            .filter(|c| wanted.iter().any(|w| w == c))
            .collect()
    };
    let scene = Scene::builtin();
    let options = RenderOptions {
        width: size,
        height: size,
        ..Default::default()
    };
    let staging = |size: u64, usage: wgpu::BufferUsages| {
        gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("memory bench"),
            size,
            usage,
            mapped_at_creation: false,
        })
    };
    println!("| case | frames | RSS after 1/10, MiB | RSS at end, MiB | KiB a frame (2nd half) |");
    println!("|---|---|---|---|---|");
    for case in cases {
        match case {
            "frames" | "frames-no-readback" | "frames-fixed-time" => {
                let mut renderer = Renderer::new(&gpu, options.clone()).expect("renderer");
                if case == "frames-no-readback" {
                    renderer.set_readback(Readback::NONE);
                }
                let fixed = case == "frames-fixed-time";
                measure(case, frames, |i| {
                    let time = if fixed { 1.0 } else { (i % 240) as f32 / 24.0 };
                    renderer.render(&scene, time).expect("frame");
                })
            }
            "frames-untimed" => {
                let untimed = untimed_gpu(&gpu);
                assert!(!untimed.supports_timestamps());
                let mut renderer = Renderer::new(&untimed, options.clone()).expect("renderer");
                measure(case, frames, |i| {
                    renderer
                        .render(&scene, (i % 240) as f32 / 24.0)
                        .expect("frame");
                })
            }
            "submit" => measure(case, frames, |_| {
                let index = gpu.submit(gpu.encoder("empty")).expect("submit");
                wait(&gpu, index);
            }),
            "raw-submit" => measure(case, frames, |_| {
                let index = gpu.queue.submit([gpu.encoder("empty").finish()]);
                wait(&gpu, index);
            }),
            "compute-pass" => measure(case, frames, |_| {
                let mut encoder = gpu.encoder("pass");
                drop(encoder.begin_compute_pass(&Default::default()));
                wait(&gpu, gpu.queue.submit([encoder.finish()]));
            }),
            "timestamps" => {
                if !gpu.supports_timestamps() {
                    eprintln!("timestamps: the adapter has no timestamp queries, skipped");
                    continue;
                }
                let set = gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("memory bench"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2,
                });
                let resolved = staging(
                    16,
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                );
                let readback = staging(
                    16,
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                );
                measure(case, frames, |_| {
                    let mut encoder = gpu.encoder("timestamps");
                    drop(encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: None,
                        timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                            query_set: &set,
                            beginning_of_pass_write_index: Some(0),
                            end_of_pass_write_index: Some(1),
                        }),
                    }));
                    encoder.resolve_query_set(&set, 0..2, &resolved, 0);
                    encoder.copy_buffer_to_buffer(&resolved, 0, &readback, 0, 16);
                    let index = gpu.queue.submit([encoder.finish()]);
                    gpu.read_mapped_after(&readback, Some(index), "timestamps", |_| ())
                        .expect("map");
                })
            }
            "map" => {
                let source = staging(
                    1 << 16,
                    wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::STORAGE,
                );
                let readback = staging(
                    1 << 16,
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                );
                measure(case, frames, |_| {
                    let mut encoder = gpu.encoder("map");
                    encoder.copy_buffer_to_buffer(&source, 0, &readback, 0, 1 << 16);
                    let index = gpu.queue.submit([encoder.finish()]);
                    gpu.read_mapped_after(&readback, Some(index), "map", |_| ())
                        .expect("map");
                })
            }
            "write-buffer" => {
                let target = staging(
                    4096,
                    wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::STORAGE,
                );
                let data = vec![7u8; 4096];
                measure(case, frames, |_| {
                    gpu.queue.write_buffer(&target, 0, &data);
                    wait(&gpu, gpu.queue.submit([]));
                })
            }
            "dispatch" | "bind-group" | "indirect" => {
                let module = gpu
                    .device
                    .create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some("memory bench"),
                        source: wgpu::ShaderSource::Wgsl(
                            "@group(0) @binding(0) var<storage, read_write> data: array<u32>;\n\
                             @compute @workgroup_size(64) fn main(@builtin(global_invocation_id) \
                             id: vec3<u32>) { data[id.x] += 1u; }"
                                .into(),
                        ),
                    });
                let pipeline =
                    gpu.device
                        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                            label: Some("memory bench"),
                            layout: None,
                            module: &module,
                            entry_point: Some("main"),
                            compilation_options: Default::default(),
                            cache: None,
                        });
                let data = staging(256, wgpu::BufferUsages::STORAGE);
                let bind = || {
                    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("memory bench"),
                        layout: &pipeline.get_bind_group_layout(0),
                        entries: &[wgpu::BindGroupEntry {
                            binding: 0,
                            resource: data.as_entire_binding(),
                        }],
                    })
                };
                let once = bind();
                let args = gpu
                    .upload("indirect args", &[1u32, 1, 1], wgpu::BufferUsages::INDIRECT)
                    .expect("args");
                measure(case, frames, |_| {
                    let fresh = (case == "bind-group").then(bind);
                    let mut encoder = gpu.encoder("dispatch");
                    {
                        let mut pass = encoder.begin_compute_pass(&Default::default());
                        pass.set_pipeline(&pipeline);
                        pass.set_bind_group(0, fresh.as_ref().unwrap_or(&once), &[]);
                        if case == "indirect" {
                            pass.dispatch_workgroups_indirect(&args, 0);
                        } else {
                            pass.dispatch_workgroups(1, 1, 1);
                        }
                    }
                    wait(&gpu, gpu.queue.submit([encoder.finish()]));
                })
            }
            _ => unreachable!("cases come from the list"),
        };
    }
}
