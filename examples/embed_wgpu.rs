//! gridrt inside a wgpu program that owns its device: the program makes its adapter, device
//! and a texture of its own; gridrt adopts the device ([`Gpu::from_device`]), renders into
//! the program's texture with no CPU readback ([`Readback::NONE`],
//! [`Renderer::copy_image_to_texture`]), and the program goes on using the texture (here it
//! reads it back once to save it, where a windowed program would sample it in a render pass).
//!
//! `cargo run --release --example embed_wgpu -- [OUT.png]` (default out/embed.png)

use std::error::Error;

use gridrt::render::{Readback, RenderOptions, Renderer};
use gridrt::scene::Scene;
use gridrt::Gpu;

const WIDTH: u32 = 320;
const HEIGHT: u32 = 180;

fn main() -> Result<(), Box<dyn Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/embed.png".into());

    // The application's own wgpu setup.
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("application"),
        // gridrt needs more storage buffers per stage than WebGPU's defaults.
        required_limits: Gpu::required_limits()?.using_resolution(adapter.limits()),
        ..Default::default()
    }))?;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("application texture"),
        size: wgpu::Extent3d {
            width: WIDTH,
            height: HEIGHT,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });

    // gridrt on that device.
    let gpu = Gpu::from_device(device.clone(), queue.clone(), adapter.get_info())?;
    println!("{}", gpu.describe());
    let mut renderer = Renderer::new(
        &gpu,
        RenderOptions {
            width: WIDTH,
            height: HEIGHT,
            ..Default::default()
        },
    )?;
    renderer.set_readback(Readback::NONE);
    let scene = Scene::builtin();
    for step in 0..4 {
        let frame = renderer.render(&scene, 1.0 + step as f32 * 0.5)?;
        let mut encoder = device.create_command_encoder(&Default::default());
        renderer.copy_image_to_texture(&mut encoder, &texture)?;
        // ... the application would record its own passes sampling `texture` here ...
        queue.submit([encoder.finish()]);
        println!(
            "frame {step}: {:.1} ms, {} bytes read back per pixel",
            frame.stats.wall_ms,
            frame.rgba8.len() / (WIDTH * HEIGHT) as usize
        );
    }

    // The application reads its texture once, to show what it holds.
    let padded = (4 * WIDTH).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("save"),
        size: u64::from(padded * HEIGHT),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: None,
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    let pixels = gpu.read_mapped(&staging, "saving the texture", |view| {
        view.chunks(padded as usize)
            .flat_map(|row| row[..4 * WIDTH as usize].to_vec())
            .collect::<Vec<u8>>()
    })?;
    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir)?;
    }
    image::save_buffer(&out, &pixels, WIDTH, HEIGHT, image::ColorType::Rgba8)?;
    println!("wrote {out}");
    Ok(())
}
