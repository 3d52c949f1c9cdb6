//! The crate as a program embedding it uses it: scenes from caller arrays with typed errors,
//! per-frame vertex and transform updates, frames kept on the GPU, copies into the caller's
//! texture, a device adopted from the caller, and frames in flight together.

mod common;

use common::gpu;
use glam::Vec3;
use gridrt::render::{Readback, RenderOptions, Renderer};
use gridrt::scene::{
    Camera, Light, LightKind, Material, MeshInput, MeshTransform, Scene, SceneInput,
    SceneInputError,
};

const SIZE: u32 = 48;

fn options() -> RenderOptions {
    RenderOptions {
        width: SIZE,
        height: SIZE,
        ..Default::default()
    }
}

/// A grid of `n` x `n` quads in the z = 0 plane spanning [-1, 1]² shifted by `dx` (positions
/// multiples of 1/64, so shifts by such values are exact).
fn sheet(n: u32, dx: f32) -> MeshInput {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let s = |k: u32| -1.0 + 2.0 * k as f32 / n as f32;
            positions.push([s(i) + dx, s(j), 0.0]);
        }
    }
    let mut indices = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let v = j * (n + 1) + i;
            indices.push([v, v + 1, v + n + 2]);
            indices.push([v, v + n + 2, v + n + 1]);
        }
    }
    MeshInput::new("sheet", positions, indices)
}

fn camera() -> Camera {
    Camera {
        eye: Vec3::new(0.0, 0.0, 4.0),
        target: Vec3::ZERO,
        up: Vec3::Y,
        fov_y_degrees: 45.0,
        width: SIZE,
        height: SIZE,
    }
}

/// `mesh` with a white material, [`camera`] and a fixed point light (a generated headlight
/// would depend on the mesh's bounds).
fn scene_with(mesh: MeshInput) -> Scene {
    SceneInput::new()
        .mesh(mesh)
        .material(Material::diffuse("white", [0.8, 0.8, 0.8]))
        .camera(camera())
        .light(Light {
            name: "key".into(),
            kind: LightKind::Point,
            position: Vec3::new(1.0, 2.0, 4.0),
            direction: Vec3::NEG_Z,
            color: [1.0; 3],
            intensity: 20.0,
            range: None,
        })
        .build()
        .unwrap()
}

#[test]
fn invalid_caller_data_gets_typed_errors() {
    let build = |mesh: MeshInput| SceneInput::new().mesh(mesh).build();
    let mut bad = sheet(2, 0.0);
    bad.normals = Some(vec![[0.0, 0.0, 1.0]; 3]);
    assert!(matches!(
        build(bad),
        Err(SceneInputError::Length {
            what: "normals",
            got: 3,
            expected: 9,
            ..
        })
    ));
    let mut bad = sheet(2, 0.0);
    bad.indices[5] = [0, 1, 9];
    assert!(matches!(
        build(bad),
        Err(SceneInputError::VertexIndex {
            triangle: 5,
            index: 9,
            vertices: 9,
            ..
        })
    ));
    let mut bad = sheet(2, 0.0);
    bad.positions[4][1] = f32::NAN;
    assert!(matches!(
        build(bad),
        Err(SceneInputError::NonFinite {
            what: "position",
            element: 4,
            ..
        })
    ));
    let mut bad = sheet(2, 0.0);
    bad.uvs = Some(vec![[0.0, f32::INFINITY]; 9]);
    assert!(matches!(
        build(bad),
        Err(SceneInputError::NonFinite {
            what: "uv",
            element: 0,
            ..
        })
    ));
    let mut bad = sheet(2, 0.0);
    bad.triangle_materials = Some(vec![0; 7]);
    assert!(matches!(
        build(bad),
        Err(SceneInputError::Length {
            what: "triangle_materials",
            got: 7,
            expected: 8,
            ..
        })
    ));
    let mut bad = sheet(2, 0.0);
    bad.material = 1;
    assert!(matches!(
        build(bad),
        Err(SceneInputError::MaterialIndex {
            material: 1,
            materials: 1,
            ..
        })
    ));
    assert!(matches!(
        SceneInput::new().build(),
        Err(SceneInputError::NoTriangles)
    ));
    let mut blind = camera();
    blind.target = blind.eye;
    assert!(matches!(
        SceneInput::new().mesh(sheet(1, 0.0)).camera(blind).build(),
        Err(SceneInputError::Camera { camera: 0, .. })
    ));
    let light = Light {
        name: "l".into(),
        kind: LightKind::Point,
        position: Vec3::new(0.0, 0.0, f32::NAN),
        direction: Vec3::NEG_Z,
        color: [1.0; 3],
        intensity: 1.0,
        range: None,
    };
    assert!(matches!(
        SceneInput::new()
            .mesh(sheet(1, 0.0))
            .light(light.clone())
            .build(),
        Err(SceneInputError::Light { light: 0, .. })
    ));
    // A range of 0 would reach everywhere on the GPU, which reads 0 as no range.
    for range in [0.0, -2.0] {
        let reachless = Light {
            position: Vec3::new(0.0, 0.0, 1.0),
            range: Some(range),
            ..light.clone()
        };
        assert!(matches!(
            SceneInput::new()
                .mesh(sheet(1, 0.0))
                .light(reachless)
                .build(),
            Err(SceneInputError::Light {
                light: 0,
                reason: "range must be > 0"
            })
        ));
    }

    let mut scene = scene_with(sheet(2, 0.0));
    assert!(matches!(
        scene.set_mesh_positions(0, &[[0.0; 3]; 8], None),
        Err(SceneInputError::Length {
            what: "positions",
            got: 8,
            expected: 9,
            ..
        })
    ));
    assert!(matches!(
        scene.set_mesh_positions(1, &[[0.0; 3]; 9], None),
        Err(SceneInputError::UnknownMesh { mesh: 1, meshes: 1 })
    ));
    assert!(matches!(
        scene.set_mesh_positions(0, &[[f32::NAN; 3]; 9], None),
        Err(SceneInputError::NonFinite { .. })
    ));
    let nan_move = MeshTransform {
        translation: Vec3::splat(f32::NAN),
        ..Default::default()
    };
    assert!(matches!(
        scene.set_mesh_transform(0, nan_move),
        Err(SceneInputError::NonFinite {
            what: "transform",
            ..
        })
    ));
    assert!(matches!(
        Scene::builtin().set_mesh_transform(0, MeshTransform::default()),
        Err(SceneInputError::NotAnInputScene { mesh: 0 })
    ));
}

#[test]
fn a_caller_scene_renders_what_it_describes() {
    let scene = SceneInput::new()
        .mesh(sheet(4, 0.0))
        .camera(camera())
        .build()
        .unwrap();
    assert_eq!(scene.triangle_count(), 32);
    assert_eq!(scene.light_count(), 1, "a headlight when none is given");
    let frame = Renderer::new(gpu(), options())
        .unwrap()
        .render(&scene, 0.0)
        .unwrap();
    // The sheet spans [-1, 1]² at distance 4 with a 45° fov: the centre pixel sees it, the
    // corner pixel misses it.
    let centre = (SIZE / 2 * SIZE + SIZE / 2) as usize;
    assert!(frame.aovs.prim[centre] < 32);
    assert_eq!(frame.aovs.prim[0], u32::MAX);
    assert!((frame.aovs.depth[centre] - 4.0).abs() < 1e-3);
}

#[test]
fn moved_vertices_render_like_a_scene_built_with_them() {
    let mut scene = scene_with(sheet(4, 0.0));
    let mut renderer = Renderer::new(gpu(), options()).unwrap();
    let before = renderer.render(&scene, 0.0).unwrap();
    let identity = scene.identity();
    let moved: Vec<[f32; 3]> = sheet(4, 0.375).positions;
    scene.set_mesh_positions(0, &moved, None).unwrap();
    assert_eq!(
        scene.identity(),
        identity,
        "the same scene, topology untouched"
    );
    let after = renderer.render(&scene, 0.0).unwrap();
    assert_ne!(before.aovs.prim, after.aovs.prim, "the move is visible");
    let fresh = Renderer::new(gpu(), options())
        .unwrap()
        .render(&scene_with(sheet(4, 0.375)), 0.0)
        .unwrap();
    assert!(after.aovs.prim == fresh.aovs.prim, "triangle ids");
    assert!(after.aovs.depth == fresh.aovs.depth, "depths");
    assert!(after.rgba8 == fresh.rgba8, "image");

    // A mesh transform moves it the same way (exact: a translation by a multiple of 1/64).
    let mut transformed = scene_with(sheet(4, 0.0));
    transformed
        .set_mesh_transform(
            0,
            MeshTransform {
                translation: Vec3::new(0.375, 0.0, 0.0),
                ..Default::default()
            },
        )
        .unwrap();
    let by_transform = renderer.render(&transformed, 0.0).unwrap();
    assert!(by_transform.aovs.prim == fresh.aovs.prim, "triangle ids");
}

#[test]
fn frames_stay_on_the_gpu_unless_asked_for() {
    let scene = Scene::builtin();
    let mut renderer = Renderer::new(gpu(), options()).unwrap();
    let full = renderer.render(&scene, 2.0).unwrap();
    renderer.set_readback(Readback::NONE);
    let bare = renderer.render(&scene, 2.0).unwrap();
    assert!(bare.rgba8.is_empty() && bare.linear.is_empty());
    assert!(bare.aovs.prim.is_empty() && bare.aovs.heat.is_empty());
    assert_eq!(
        bare.stats.pairs, full.stats.pairs,
        "counters still come back"
    );
    let pixels = (SIZE * SIZE) as usize;
    let on_gpu: Vec<u32> = gpu()
        .read_buffer(renderer.outputs().unwrap().rgba8, pixels)
        .unwrap();
    assert_eq!(bytemuck::cast_slice::<u32, u8>(&on_gpu), &full.rgba8[..]);
    let hits: Vec<[u32; 4]> = gpu()
        .read_buffer(renderer.outputs().unwrap().hits, pixels)
        .unwrap();
    let prim: Vec<u32> = hits.iter().map(|h| h[1]).collect();
    assert_eq!(prim, full.aovs.prim);

    renderer.set_readback(Readback {
        aovs: true,
        ..Readback::NONE
    });
    let aovs_only = renderer.render(&scene, 2.0).unwrap();
    assert!(aovs_only.rgba8.is_empty());
    assert_eq!(aovs_only.aovs.prim, full.aovs.prim);
    assert_eq!(aovs_only.aovs.normal, full.aovs.normal);
}

#[test]
fn frames_in_flight_together_equal_frames_rendered_alone() {
    let scene = Scene::builtin();
    let mut renderer = Renderer::new(gpu(), options()).unwrap();
    let first = renderer.submit(&scene, 1.0).unwrap();
    let second = renderer.submit(&scene, 5.0).unwrap();
    let (first, second) = (
        renderer.finish(&scene, first).unwrap(),
        renderer.finish(&scene, second).unwrap(),
    );
    let mut alone = Renderer::new(gpu(), options()).unwrap();
    assert!(first.rgba8 == alone.render(&scene, 1.0).unwrap().rgba8);
    assert!(second.rgba8 == alone.render(&scene, 5.0).unwrap().rgba8);
    assert!(first.aovs == alone.render(&scene, 1.0).unwrap().aovs);
}

/// The first `width` x `height` texels of an Rgba8 texture, read back by the "application".
fn read_texture(texture: &wgpu::Texture, width: u32, height: u32) -> Vec<u8> {
    let gpu = gpu();
    let padded = (4 * texture.width()).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("texture readback"),
        size: u64::from(padded * texture.height()),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.encoder("read texture");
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
    gpu.submit_and_wait(encoder).unwrap();
    gpu.read_mapped(&staging, "texture", |view| {
        (0..height as usize)
            .flat_map(|row| {
                let start = row * padded as usize;
                view[start..start + 4 * width as usize].to_vec()
            })
            .collect()
    })
    .unwrap()
}

#[test]
fn the_image_copies_into_the_callers_texture() {
    let scene = Scene::builtin();
    // 64 wide: rows of 256 bytes, one copy; 40 wide: a copy per row.
    for (width, height) in [(64, 24), (40, 30)] {
        let mut renderer = Renderer::new(
            gpu(),
            RenderOptions {
                width,
                height,
                ..Default::default()
            },
        )
        .unwrap();
        let frame = renderer.render(&scene, 3.0).unwrap();
        let texture = gpu().device.create_texture(&wgpu::TextureDescriptor {
            label: Some("app texture"),
            size: wgpu::Extent3d {
                width: width + 3,
                height: height + 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let mut encoder = gpu().encoder("app frame");
        renderer
            .copy_image_to_texture(&mut encoder, &texture)
            .unwrap();
        gpu().submit_and_wait(encoder).unwrap();
        assert_eq!(
            read_texture(&texture, width, height),
            frame.rgba8,
            "{width}x{height}"
        );

        let small = gpu().device.create_texture(&wgpu::TextureDescriptor {
            label: Some("too small"),
            size: wgpu::Extent3d {
                width: width - 1,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            usage: wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let mut encoder = gpu().encoder("bad copy");
        let error = renderer
            .copy_image_to_texture(&mut encoder, &small)
            .unwrap_err();
        assert!(error.to_string().contains("at least"), "{error}");
    }
}

#[test]
fn a_device_the_caller_made_is_adopted_or_refused_with_the_missing_limit() {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
    let info = gpu().adapter_info.clone();
    let adapter = pollster::block_on(instance.enumerate_adapters(backends))
        .into_iter()
        .find(|a| a.get_info().name == info.name)
        .expect("the test adapter");
    let device = |limits: wgpu::Limits| {
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("application device"),
            required_limits: limits,
            ..Default::default()
        }))
        .unwrap()
    };
    let required = gridrt::Gpu::required_limits().unwrap();
    assert!(required.max_storage_buffers_per_shader_stage > 8);
    let too_few = wgpu::Limits {
        max_storage_buffers_per_shader_stage: 4,
        ..Default::default()
    };
    let (d, q) = device(too_few);
    let error = gridrt::Gpu::from_device(d, q, adapter.get_info())
        .err()
        .expect("refused");
    let message = error.to_string();
    assert!(
        message.contains("max_storage_buffers_per_shader_stage is 4, needs"),
        "{message}"
    );

    let (d, q) = device(adapter.limits());
    let adopted = gridrt::Gpu::from_device(d.clone(), q, adapter.get_info()).unwrap();
    let frame = Renderer::new(&adopted, options())
        .unwrap()
        .render(&Scene::builtin(), 1.0)
        .unwrap();
    let reference = Renderer::new(gpu(), options())
        .unwrap()
        .render(&Scene::builtin(), 1.0)
        .unwrap();
    assert_eq!(frame.aovs.prim, reference.aovs.prim);
    // The application's device handle is the one gridrt renders with.
    assert_eq!(adopted.device, d);
}

/// The test adapter as a device whose storage bindings hold 1 MiB: 65536 pixels of 16 bytes,
/// 32768 triangles of 32 bytes (bounds, footprints), 21845 triangles' corners in one window.
fn small_binding_gpu() -> gridrt::Gpu {
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::all());
    let info = gpu().adapter_info.clone();
    let adapter = pollster::block_on(instance.enumerate_adapters(backends))
        .into_iter()
        .find(|a| a.get_info().name == info.name)
        .expect("the test adapter");
    let mut limits = adapter.limits();
    limits.max_storage_buffer_binding_size = 1 << 20;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("small bindings"),
        required_limits: limits,
        ..Default::default()
    }))
    .unwrap();
    let small = gridrt::Gpu::from_device(device, queue, adapter.get_info()).unwrap();
    assert_eq!(small.max_storage_binding(), 1 << 20);
    small
}

#[test]
fn scenes_beyond_one_binding_render_and_trace_as_where_they_fit() {
    use gridrt::internals::kernel::{first_window, windowed_max_bytes, windowed_min_bytes};
    use gridrt::render::Accel;
    use gridrt::trace::{Ray, Tracer, TracerOptions};
    let small = small_binding_gpu();
    // The windows: whole triangles, both non-empty, the second within one binding.
    let most = windowed_max_bytes(&small, 48);
    for size in [
        windowed_min_bytes(&small, 48),
        1 << 20,
        (1 << 20) + 48,
        3 << 19,
        most,
    ] {
        let first = first_window(&small, size, 48);
        assert!(
            first > 0 && first % 48 == 0 && first <= 1 << 20,
            "{size}: {first}"
        );
        assert!(
            size - first >= 48 && size - first <= 1 << 20,
            "{size}: {first}"
        );
    }
    assert_eq!(
        first_window(&small, windowed_min_bytes(&small, 48) - 4, 48),
        0
    );
    // 25992 triangles on 13225 vertices: corners and rest vertices fill their first windows
    // (21845 triangles, 13107 vertices at most) and spill into the second (the sheet's top
    // rows); the uniform grid's candidates still fit one binding.
    let beyond_first = (1u32 << 20) / 48;
    let scene = scene_with(sheet(114, 0.0));
    for accel in [Accel::Grids, Accel::Uniform] {
        let options = RenderOptions {
            width: 96,
            height: 96,
            accel,
            ..Default::default()
        };
        let split = Renderer::new(&small, options.clone())
            .unwrap()
            .render(&scene, 0.0)
            .unwrap();
        let whole = Renderer::new(gpu(), options)
            .unwrap()
            .render(&scene, 0.0)
            .unwrap();
        assert!(
            split
                .aovs
                .prim
                .iter()
                .any(|&p| p != u32::MAX && p >= beyond_first),
            "{accel:?}: no pixel sees the second window"
        );
        assert_eq!(split.aovs.prim, whole.aovs.prim, "{accel:?}");
        assert_eq!(split.aovs.shadow, whole.aovs.shadow, "{accel:?}");
        if common::hits::bit_exact_adapter() {
            assert!(split.rgba8 == whole.rgba8, "{accel:?} image");
        }
    }
    // The Tracer (the scene's shared vertices: a soup has three a triangle), rays down onto
    // the sheet, slightly slanted, over all of it.
    let mut rng = common::rng(13);
    let rays: Vec<Ray> = (0..4096)
        .map(|_| {
            use rand::Rng;
            let (x, y) = (rng.random_range(-1.1..1.1), rng.random_range(-1.1..1.1));
            Ray {
                origin: [x, y, 1.0],
                t_min: 0.0,
                direction: [
                    rng.random_range(-0.1..0.1),
                    rng.random_range(-0.1..0.1),
                    -1.0,
                ],
                t_max: f32::INFINITY,
            }
        })
        .collect();
    let mut split = Tracer::new(&small, TracerOptions::default()).unwrap();
    let mut whole = Tracer::new(gpu(), TracerOptions::default()).unwrap();
    split.load_scene(&scene, 0.0).unwrap();
    whole.load_scene(&scene, 0.0).unwrap();
    let split_hits = split.closest_hits(&rays).unwrap();
    let whole_hits = whole.closest_hits(&rays).unwrap();
    assert!(split_hits
        .iter()
        .any(|h| h.triangle != u32::MAX && h.triangle >= beyond_first));
    for (i, (a, b)) in split_hits.iter().zip(&whole_hits).enumerate() {
        assert_eq!(
            common::hits::hit_bits(a),
            common::hits::hit_bits(b),
            "ray {i}"
        );
    }
    assert_eq!(
        split.any_hits(&rays).unwrap(),
        whole.any_hits(&rays).unwrap()
    );
    // The same triangles as a soup: corners with equal bits share a vertex again, so it fits
    // where three vertices a triangle (77976 of 80 bytes, past both windows) would not.
    let mut soup = Tracer::new(&small, TracerOptions::default()).unwrap();
    soup.load_triangles(&scene.world_triangles(0.0)).unwrap();
    for (i, (a, b)) in soup
        .closest_hits(&rays)
        .unwrap()
        .iter()
        .zip(&whole_hits)
        .enumerate()
    {
        assert_eq!(
            common::hits::hit_bits(a),
            common::hits::hit_bits(b),
            "soup ray {i}"
        );
    }
}

#[test]
fn images_beyond_one_binding_render_in_tiles_scenes_fail_naming_the_largest_that_fits() {
    let small = small_binding_gpu();
    let sized = |width, height| RenderOptions {
        width,
        height,
        ..Default::default()
    };
    // 131072 pixels: two tiles of 512x128, stitched into the frame the test device renders.
    let scene = scene_with(sheet(16, 0.0));
    let mut renderer = Renderer::new(&small, sized(512, 256)).unwrap();
    assert_eq!(renderer.tile_count(), 2);
    let tiled = renderer.render(&scene, 2.0).unwrap();
    let whole = Renderer::new(gpu(), sized(512, 256))
        .unwrap()
        .render(&scene, 2.0)
        .unwrap();
    assert!(tiled.aovs.prim.iter().any(|&p| p != u32::MAX));
    assert_eq!(tiled.aovs.prim, whole.aovs.prim);
    assert_eq!(tiled.aovs.shadow, whole.aovs.shadow);
    if common::hits::bit_exact_adapter() {
        assert!(tiled.rgba8 == whole.rgba8, "image");
    }
    // Only the last tile is left on the GPU: what needs the whole frame there is refused.
    let error = renderer.outputs().err().expect("tiled");
    assert!(
        error.to_string().contains("in 2 tiles of 512x128"),
        "{error}"
    );
    let texture = small.device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: 512,
            height: 256,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let mut encoder = small.encoder("tiled copy");
    let error = renderer
        .copy_image_to_texture(&mut encoder, &texture)
        .expect_err("tiled");
    assert!(
        matches!(error, gridrt::GpuError::TiledFrame { .. }),
        "{error}"
    );

    let mut renderer = Renderer::new(&small, sized(32, 32)).unwrap();
    let error = renderer
        .render(&scene_with(sheet(129, 0.0)), 0.0)
        .expect_err("33282 triangles do not fit");
    match &error {
        gridrt::GpuError::SceneTooLarge {
            what: "triangle",
            count: 33282,
            bytes_each: 32,
            max_count: 32768,
            ..
        } => {}
        other => panic!("{other}"),
    }
    // The Tracer refuses it with the same error.
    let mut tracer =
        gridrt::trace::Tracer::new(&small, gridrt::trace::TracerOptions::default()).unwrap();
    let error = tracer
        .load_scene(&scene_with(sheet(129, 0.0)), 0.0)
        .expect_err("33282 triangles do not fit");
    assert!(
        matches!(
            error,
            gridrt::GpuError::SceneTooLarge {
                count: 33282,
                max_count: 32768,
                ..
            }
        ),
        "{error}"
    );
}

#[test]
fn shading_constants_that_cannot_shade_are_refused() {
    for (what, change) in [
        (
            "exposure NaN",
            (|o| o.shading.exposure = f32::NAN) as fn(&mut RenderOptions),
        ),
        ("light_scale -1", |o| o.shading.light_scale = -1.0),
        ("background inf", |o| {
            o.shading.background[1] = f32::INFINITY
        }),
        ("ambient -0.1", |o| o.shading.ambient[2] = -0.1),
    ] {
        let mut o = options();
        change(&mut o);
        let Err(error) = Renderer::new(gpu(), o) else {
            panic!("{what} was accepted");
        };
        assert!(
            error
                .to_string()
                .contains("shading: background, ambient, exposure and light_scale"),
            "{what}: {error}"
        );
    }
}
