// Whitted-style shading of the primary hits: Lambertian diffuse under point and spot lights
// (inverse-square falloff, glTF KHR_lights_punctual range window and smooth cone falloff),
// each light counted where its bit in the shadow mask says it reaches the point unoccluded,
// diffuse textures sampled with UVs, smooth vertex normals where given, emission and a small
// ambient term. Writes linear HDR radiance and the tonemapped sRGB RGBA8 image. One
// invocation per pixel. Checked against closed-form radiance in `tests/shading.rs`.

#import "shared/projection.wgsl"
#import "shared/intersect.wgsl"
#import "shared/scene_types.wgsl"
#import "shared/shadow_ray.wgsl"

const NO_TEXTURE: u32 = 0xffffffffu;

struct ShadeParams {
    background: vec3<f32>,
    light_count: u32,
    ambient: vec3<f32>,
    exposure: f32,
    triangle_count: u32,
    material_count: u32,
    texture_count: u32,
    vertex_count: u32,
}

struct TextureInfo {
    // First texel in `texels`.
    offset: u32,
    width: u32,
    height: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: ShadeParams;
@group(0) @binding(1) var<uniform> camera: GpuCamera;
@group(0) @binding(2) var<storage, read> hits: array<RayHit>;
@group(0) @binding(3) var<storage, read> triangles: array<Triangle>;
@group(0) @binding(4) var<storage, read> rest_vertices: array<DeformVertex>;
@group(0) @binding(5) var<storage, read> normals: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> triangle_vertices: array<vec4<f32>>;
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

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        return c / 12.92;
    }
    return pow((c + 0.055) / 1.055, 2.4);
}

fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.0031308 {
        return 12.92 * c;
    }
    return 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}

// Nearest texel with wrap-around; v = 0 is the image's top row (as glTF and the loaders do).
fn sample_texture(index: u32, uv: vec2<f32>) -> vec3<f32> {
    let info = textures[index];
    let wrapped = uv - floor(uv);
    let x = min(u32(wrapped.x * f32(info.width)), info.width - 1u);
    let y = min(u32(wrapped.y * f32(info.height)), info.height - 1u);
    let texel = unpack4x8unorm(texels[info.offset + y * info.width + x]);
    return vec3<f32>(srgb_to_linear(texel.x), srgb_to_linear(texel.y), srgb_to_linear(texel.z));
}

// glTF KHR_lights_punctual: range window and smooth spot cone.
fn light_attenuation(light: GpuLight, to_light: vec3<f32>, distance: f32) -> f32 {
    var attenuation = 1.0 / max(distance * distance, 1e-8);
    if light.range > 0.0 {
        let ratio = distance / light.range;
        attenuation *= clamp(1.0 - ratio * ratio * ratio * ratio, 0.0, 1.0);
    }
    if light.kind == 1u {
        let cos_angle = -dot3(light.direction, to_light);
        let scale = 1.0 / max(light.cos_inner - light.cos_outer, 1e-4);
        let cone = clamp((cos_angle - light.cos_outer) * scale, 0.0, 1.0);
        attenuation *= cone * cone;
    }
    return attenuation;
}

// Narkowicz's fit of the ACES filmic curve.
fn tonemap(x: vec3<f32>) -> vec3<f32> {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

// Radiance towards the camera; also stores the shading normal of `pixel`.
fn shade_hit(pixel: u32, hit: RayHit, direction: vec3<f32>) -> vec3<f32> {
    if hit.triangle >= params.triangle_count {
        normal_out[pixel] = vec4<f32>(0.0);
        return params.background;
    }
    let triangle = triangles[hit.triangle];
    let w = 1.0 - hit.u - hit.v;
    let v0 = triangle_vertices[3u * hit.triangle].xyz;
    let v1 = triangle_vertices[3u * hit.triangle + 1u].xyz;
    let v2 = triangle_vertices[3u * hit.triangle + 2u].xyz;
    let point = surface_point(v0, v1, v2, hit.u, hit.v);
    let pixels = camera.width * camera.height;
    var geometric = cross3(v1 - v0, v2 - v0);
    geometric = geometric / sqrt(max(dot3(geometric, geometric), 1e-30));
    let ids = triangle.indices;
    var normal = geometric;
    var uv = vec2<f32>(0.0);
    if all(ids < vec3<u32>(params.vertex_count)) {
        let interpolated = w * normals[ids.x].xyz + hit.u * normals[ids.y].xyz + hit.v * normals[ids.z].xyz;
        let length_squared = dot3(interpolated, interpolated);
        if length_squared > 1e-12 {
            normal = interpolated / sqrt(length_squared);
        }
        uv = w * rest_vertices[ids.x].uv + hit.u * rest_vertices[ids.y].uv + hit.v * rest_vertices[ids.z].uv;
    }
    // Shade the side the ray sees.
    if dot3(geometric, direction) > 0.0 {
        geometric = -geometric;
    }
    if dot3(normal, geometric) < 0.0 {
        normal = -normal;
    }
    normal_out[pixel] = vec4<f32>(normal, 0.0);
    var base = vec3<f32>(0.8);
    var emission = vec3<f32>(0.0);
    if triangle.material < params.material_count {
        let material = materials[triangle.material];
        base = material.base_color;
        if material.texture != NO_TEXTURE && material.texture < params.texture_count {
            base *= sample_texture(material.texture, uv);
        }
        emission = material.emission;
    }
    var irradiance = vec3<f32>(0.0);
    for (var i = 0u; i < params.light_count; i++) {
        if (shadow_mask[(i / 32u) * pixels + pixel] & (1u << (i % 32u))) == 0u {
            continue;
        }
        let light = lights[i];
        let offset = light.position - point;
        let distance = sqrt(dot3(offset, offset));
        let to_light = offset / max(distance, 1e-20);
        let cosine = dot3(normal, to_light);
        if cosine > 0.0 && dot3(geometric, to_light) > 0.0 {
            irradiance += light.color * (light.intensity * cosine * light_attenuation(light, to_light, distance));
        }
    }
    return emission + base * (irradiance / PI + params.ambient);
}

@compute @workgroup_size(8, 8)
fn shade(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= camera.width || id.y >= camera.height {
        return;
    }
    let pixel = id.y * camera.width + id.x;
    let radiance = shade_hit(pixel, hits[pixel], pixel_ray(camera, id.x, id.y));
    radiance_out[pixel] = vec4<f32>(radiance, 1.0);
    let mapped = tonemap(radiance * params.exposure);
    let encoded = vec4<f32>(linear_to_srgb(mapped.x), linear_to_srgb(mapped.y), linear_to_srgb(mapped.z), 1.0);
    rgba8_out[pixel] = pack4x8unorm(encoded);
}
