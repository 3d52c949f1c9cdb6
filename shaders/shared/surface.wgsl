// The shading of a hit, shared by the primary shading (`shade.wgsl`) and the secondary rays'
// (`bounce_shade.wgsl`) so both light a surface identically: the surface at a hit (point,
// facing normals, material), one light's direct contribution, the Whitted weighting of the
// local term and the tonemap. Importers declare `params: ShadeParams`, `triangles`,
// `uvs`, `positions`, `normals`, `materials`, `textures` and `texels`.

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
    // `RenderOptions::bounces`: hits of rays shallower than this spawn secondary rays.
    bounces: u32,
    // The camera grid's tiles (`shade_tiles` in `shade.wgsl`).
    tile_count: u32,
    _pad0: u32,
    _pad1: u32,
}

struct TextureInfo {
    // First texel in `texels`.
    offset: u32,
    width: u32,
    height: u32,
    _pad: u32,
}

// What shading and the spawning of secondary rays need of a hit.
struct Surface {
    hit: bool,
    point: vec3<f32>,
    // Unit shading normal on the side the ray comes from (zero for a miss).
    normal: vec3<f32>,
    // Unit geometric normal on the side the ray comes from.
    facing: vec3<f32>,
    // Whether the ray meets the side the triangle's winding faces (it enters a closed
    // transmissive mesh there).
    front: bool,
    base: vec3<f32>,
    emission: vec3<f32>,
    mirror: vec3<f32>,
    transmission: f32,
    ior: f32,
}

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
    // Selects, not branches: see `tests/common/uniform_branches.rs` (a factor of 1 where the
    // light has no range or cone leaves the product as it was).
    let ratio = distance / light.range;
    let window = clamp(1.0 - ratio * ratio * ratio * ratio, 0.0, 1.0);
    let cos_angle = -dot3(light.direction, to_light);
    let scale = 1.0 / max(light.cos_inner - light.cos_outer, 1e-4);
    let cone = clamp((cos_angle - light.cos_outer) * scale, 0.0, 1.0);
    return 1.0 / max(distance * distance, 1e-8) * select(1.0, window, light.range > 0.0)
        * select(1.0, cone * cone, light.kind == 1u);
}

// Narkowicz's fit of the ACES filmic curve.
fn tonemap(x: vec3<f32>) -> vec3<f32> {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

// The packed sRGB RGBA8 pixel of linear `radiance`.
fn encode_pixel(radiance: vec3<f32>) -> u32 {
    let mapped = tonemap(radiance * params.exposure);
    let encoded = vec4<f32>(linear_to_srgb(mapped.x), linear_to_srgb(mapped.y), linear_to_srgb(mapped.z), 1.0);
    return pack4x8unorm(encoded);
}

// The surface a ray with direction `direction` meets at `hit` (`hit == false` for a miss).
fn surface_at(hit: RayHit, direction: vec3<f32>) -> Surface {
    return surface_of(hit, direction, true, true);
}

// `surface_at` without the base colour's texture lookup (`base` is the material's colour):
// what the spawning of secondary rays and their shadow rays read, which never use `base`.
fn surface_shape_at(hit: RayHit, direction: vec3<f32>) -> Surface {
    return surface_of(hit, direction, false, true);
}

// `textured == false` skips the texture lookup; `smooth_normals == false` the vertex normals,
// which may be done when every one is zero (a mesh without normals): their interpolation is
// then zero or NaN, which leaves the geometric normal anyway.
fn surface_of(hit: RayHit, direction: vec3<f32>, textured: bool, smooth_normals: bool) -> Surface {
    var s: Surface;
    s.hit = hit.triangle < params.triangle_count;
    if !s.hit {
        return s;
    }
    let triangle = triangles[hit.triangle];
    let w = 1.0 - hit.u - hit.v;
    let ids = triangle.indices;
    // A hit triangle is valid, so its corners are its vertices' positions, bit for bit
    // (`triangle_setup.wgsl`); read per vertex, they need no corner windows and a binding fewer.
    let v0 = positions[ids.x].xyz;
    let v1 = positions[ids.y].xyz;
    let v2 = positions[ids.z].xyz;
    s.point = surface_point(v0, v1, v2, hit.u, hit.v);
    var geometric = cross3(v1 - v0, v2 - v0);
    geometric = geometric / sqrt(max(dot3(geometric, geometric), 1e-30));
    var normal = geometric;
    var uv = vec2<f32>(0.0);
    if all(ids < vec3<u32>(params.vertex_count)) {
        if smooth_normals {
            let interpolated = w * normals[ids.x].xyz + hit.u * normals[ids.y].xyz + hit.v * normals[ids.z].xyz;
            let length_squared = dot3(interpolated, interpolated);
            if length_squared > 1e-12 {
                normal = interpolated / sqrt(length_squared);
            }
        }
        uv = w * uvs[ids.x] + hit.u * uvs[ids.y] + hit.v * uvs[ids.z];
    }
    // Shade the side the ray sees.
    s.front = !(dot3(geometric, direction) > 0.0);
    if !s.front {
        geometric = -geometric;
    }
    if dot3(normal, geometric) < 0.0 {
        normal = -normal;
    }
    s.normal = normal;
    s.facing = geometric;
    s.base = vec3<f32>(0.8);
    s.ior = 1.5;
    if triangle.material < params.material_count {
        let material = materials[triangle.material];
        s.base = material.base_color;
        if textured && material.texture != NO_TEXTURE && material.texture < params.texture_count {
            s.base *= sample_texture(material.texture, uv);
        }
        s.emission = material.emission;
        s.mirror = clamp(material.mirror, vec3<f32>(0.0), vec3<f32>(1.0));
        s.transmission = clamp(material.transmission, 0.0, 1.0);
        s.ior = material.ior;
    }
    return s;
}

// Irradiance from `light` at the surface, where the caller knows the light sees the point.
fn direct_light(s: Surface, light: GpuLight) -> vec3<f32> {
    let offset = light.position - s.point;
    let distance = sqrt(dot3(offset, offset));
    let to_light = offset / max(distance, 1e-20);
    let cosine = dot3(s.normal, to_light);
    if cosine > 0.0 && dot3(s.facing, to_light) > 0.0 {
        return light.color * (light.intensity * cosine * light_attenuation(light, to_light, distance));
    }
    return vec3<f32>(0.0);
}

// Whether `light` reaches the surface at all (side, range, cone): only then may it light it.
fn light_reaches_surface(s: Surface, light: GpuLight) -> bool {
    return light_reaches(light.position, light.kind, light.direction, light.range, light.cos_outer, s.point, s.facing);
}

// The weight of the local (diffuse) term: what the mirror and transmission leave when the
// hit spawns secondary rays, all of it at the last bounce (so `--bounces 0` shades as a
// renderer without secondary rays does).
fn local_weight(s: Surface, spawns: bool) -> f32 {
    // A select: `spawns` may come from a uniform (`tests/common/uniform_branches.rs`).
    return select(1.0, max(1.0 - max(max(s.mirror.x, s.mirror.y), s.mirror.z) - s.transmission, 0.0), spawns);
}

// Radiance leaving the surface towards the ray, local terms only, under `irradiance`
// (the sum of `direct_light` over the lights that see the point); the background on a miss.
fn local_radiance(s: Surface, irradiance: vec3<f32>, spawns: bool) -> vec3<f32> {
    if !s.hit {
        return params.background;
    }
    return s.emission + (s.base * local_weight(s, spawns)) * (irradiance / PI + params.ambient);
}
