// What the bounce stages share (`secondary`): their parameters, the path record that goes
// with each secondary ray, the frame's bounce statistics words and the spawning of a hit's
// children (reflection, then refraction), operation for operation as `secondary::cpu`.
// Importers declare what `shared/surface.wgsl` asks for.

#import "shared/dispatch.wgsl"
#import "shared/ray.wgsl"
#import "shared/surface.wgsl"

const BOUNCE_GROUP_SIZE: u32 = 256u;
// Words of the bounce statistics buffer (`secondary::BounceStats`).
const STAT_NEEDED: u32 = 0u;
const STAT_WALKS_LEFT: u32 = 1u;
const STAT_RAYS: u32 = 2u;

struct BounceParams {
    pixel_count: u32,
    // Rays a list holds.
    capacity: u32,
    light_count: u32,
    // The bounce these rays belong to (1 = the primary hits' children).
    depth: u32,
    contraction_guard: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// The path a secondary ray continues: what its radiance is multiplied by, and its pixel.
struct PathInfo {
    weight: vec3<f32>,
    pixel: u32,
}

// A ray no tracer hits anything with (empty interval).
fn empty_ray() -> Ray {
    return Ray(vec3<f32>(0.0), 1.0, vec3<f32>(0.0, 0.0, 1.0), 0.0);
}

struct Children {
    count: u32,
    rays: array<Ray, 2>,
    weights: array<vec3<f32>, 2>,
}

// Reflection of unit `d` about unit `n`.
fn reflect_about(d: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    return d - mul3(n, 2.0 * dot3(d, n));
}

// Whether `hit` meets a material that mirrors or transmits: `children_of` gives no child
// otherwise (its weights are products of the clamped mirror and transmission read here, so
// with neither above zero no weight is), whatever the ray and the surface.
fn may_spawn_children(hit: RayHit) -> bool {
    if hit.triangle >= params.triangle_count {
        return false;
    }
    let index = triangles[hit.triangle].material;
    if index >= params.material_count {
        return false;
    }
    let material = materials[index];
    let mirror = clamp(material.mirror, vec3<f32>(0.0), vec3<f32>(1.0));
    return any(mirror > vec3<f32>(0.0)) || clamp(material.transmission, 0.0, 1.0) > 0.0;
}

// The children of a hit of a ray with unit direction `d` carrying `weight`: the mirror ray
// weighted by the mirror reflectance plus, for a dielectric, the transmission times the
// Fresnel reflectance (all of it under total internal reflection); the refracted ray by the
// transmission times what Fresnel leaves. Directions bend about the shading normal; a mirror
// ray that would leave below the surface reflects about the geometric normal instead.
fn children_of(d: vec3<f32>, weight: vec3<f32>, s: Surface) -> Children {
    var c: Children;
    if !s.hit {
        return c;
    }
    let n = s.normal;
    let cos_i = clamp(-dot3(d, n), 0.0, 1.0);
    var reflected_weight = s.mirror;
    var refracted_weight = 0.0;
    var refracted = vec3<f32>(0.0);
    if s.transmission > 0.0 {
        // Relative index of refraction (from the ray's side to the other).
        let eta = select(s.ior, 1.0 / s.ior, s.front);
        let sin2_t = mul(mul(eta, eta), 1.0 - mul(cos_i, cos_i));
        if sin2_t >= 1.0 {
            reflected_weight += vec3<f32>(s.transmission);
        } else {
            let cos_t = sqrt(1.0 - sin2_t);
            let eta_cos_i = mul(eta, cos_i);
            let eta_cos_t = mul(eta, cos_t);
            let rs = (eta_cos_i - cos_t) / (eta_cos_i + cos_t);
            let rp = (cos_i - eta_cos_t) / (cos_i + eta_cos_t);
            let fresnel = 0.5 * (mul(rs, rs) + mul(rp, rp));
            reflected_weight += vec3<f32>(mul(s.transmission, fresnel));
            refracted_weight = mul(s.transmission, 1.0 - fresnel);
            refracted = unit3(mul3(d, eta) + mul3(n, eta_cos_i - cos_t));
        }
    }
    let reflect_w = weight * reflected_weight;
    if max(max(reflect_w.x, reflect_w.y), reflect_w.z) > 0.0 {
        var r = unit3(reflect_about(d, n));
        if !(dot3(r, s.facing) > 0.0) {
            r = unit3(reflect_about(d, s.facing));
        }
        c.rays[0] = Ray(offset_ray_origin(s.point, s.facing), 0.0, r, f32_infinity());
        c.weights[0] = reflect_w;
        c.count = 1u;
    }
    let refract_w = weight * refracted_weight;
    if max(max(refract_w.x, refract_w.y), refract_w.z) > 0.0 {
        // Second after a mirror ray, else first (constant indices, kept in registers).
        let ray = Ray(offset_ray_origin(s.point, -s.facing), 0.0, refracted, f32_infinity());
        if c.count == 0u {
            c.rays[0] = ray;
            c.weights[0] = refract_w;
        } else {
            c.rays[1] = ray;
            c.weights[1] = refract_w;
        }
        c.count += 1u;
    }
    return c;
}
