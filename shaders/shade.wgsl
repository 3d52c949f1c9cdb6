// Whitted-style shading of the primary hits: Lambertian diffuse under point and spot lights
// (inverse-square falloff, glTF KHR_lights_punctual range window and smooth cone falloff),
// each light counted where its bit in the shadow mask says it reaches the point unoccluded,
// diffuse textures sampled with UVs, smooth vertex normals where given, emission and a small
// ambient term. Writes the tonemapped sRGB RGBA8 image and, where the frame reads them, the
// linear HDR radiance (read back or added to by the bounces) and the shading normal (read
// back). One invocation per pixel. Checked against closed-form radiance in `tests/shading.rs`.

#import "shared/surface.wgsl"

@group(0) @binding(0) var<uniform> params: ShadeParams;
@group(0) @binding(1) var<uniform> camera: GpuCamera;
@group(0) @binding(2) var<storage, read> hits: array<RayHit>;
@group(0) @binding(3) var<storage, read> triangles: array<Triangle>;
// Texture coordinates, one per vertex.
@group(0) @binding(4) var<storage, read> uvs: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read> normals: array<vec4<f32>>;
// World positions, one per vertex: the corners of the triangles `surface_at` meets.
@group(0) @binding(6) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> materials: array<GpuMaterial>;
@group(0) @binding(8) var<storage, read> lights: array<GpuLight>;
@group(0) @binding(9) var<storage, read> textures: array<TextureInfo>;
// RGBA8 texels, sRGB encoded, packed little-endian (r in the low byte).
@group(0) @binding(10) var<storage, read> texels: array<u32>;
@group(0) @binding(11) var<storage, read_write> radiance_out: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read_write> rgba8_out: array<u32>;
// The shading normal (facing the viewer) per pixel; zero for a miss.
@group(0) @binding(13) var<storage, read_write> normal_out: array<vec4<f32>>;
// Bit (light % 32) of word (light / 32) * pixels + pixel: the light reaches the pixel's point
// and nothing occludes it (written by the shadow passes).
@group(0) @binding(14) var<storage, read> shadow_mask: array<u32>;

// Radiance towards the camera; also stores the shading normal of `pixel` when asked to.
fn shade_hit(pixel: u32, hit: RayHit, direction: vec3<f32>) -> vec3<f32> {
    let s = surface_at(hit, direction);
    if params.write_normals != 0u {
        normal_out[pixel] = vec4<f32>(s.normal, 0.0);
    }
    if !s.hit {
        return params.background;
    }
    let pixels = camera.width * camera.height;
    var irradiance = vec3<f32>(0.0);
    for (var i = 0u; i < params.light_count; i++) {
        if (shadow_mask[(i / 32u) * pixels + pixel] & (1u << (i % 32u))) == 0u {
            continue;
        }
        irradiance += direct_light(s, lights[i]);
    }
    return local_radiance(s, irradiance, params.bounces > 0u);
}

@compute @workgroup_size(8, 8)
fn shade(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= camera.width || id.y >= camera.height {
        return;
    }
    let pixel = id.y * camera.width + id.x;
    let radiance = shade_hit(pixel, hits[pixel], pixel_ray(camera, id.x, id.y));
    if params.write_radiance != 0u {
        radiance_out[pixel] = vec4<f32>(radiance, 1.0);
    }
    rgba8_out[pixel] = encode_pixel(radiance);
}
