//! The `gridrt` command.

use std::process::ExitCode;

fn usage() -> &'static str {
    "usage: gridrt info    print the GPU adapter and its limits"
}

fn info() -> Result<(), gridrt::GpuError> {
    let gpu = gridrt::Gpu::new()?;
    let l = &gpu.limits;
    println!("adapter: {}", gpu.describe());
    println!(
        "timestamp queries: {}",
        if gpu.supports_timestamps() {
            "yes"
        } else {
            "no"
        }
    );
    println!(
        "max storage buffer binding: {} MiB",
        l.max_storage_buffer_binding_size >> 20
    );
    println!("max buffer size: {} MiB", l.max_buffer_size >> 20);
    println!(
        "max storage buffers per stage: {}",
        l.max_storage_buffers_per_shader_stage
    );
    println!(
        "max workgroup storage: {} KiB",
        l.max_compute_workgroup_storage_size >> 10
    );
    println!(
        "max invocations per workgroup: {}",
        l.max_compute_invocations_per_workgroup
    );
    println!(
        "max workgroups per dimension: {}",
        l.max_compute_workgroups_per_dimension
    );
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("info") if args.len() == 1 => match info() {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("gridrt info: {e}");
                ExitCode::FAILURE
            }
        },
        Some("-h" | "--help") => {
            println!("{}", usage());
            ExitCode::SUCCESS
        }
        _ => {
            eprintln!("{}", usage());
            ExitCode::from(2)
        }
    }
}
