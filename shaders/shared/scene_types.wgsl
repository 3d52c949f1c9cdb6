// The scene's GPU structs, declared once for every shader (their Rust twins are checked by
// `tests/shaders.rs`): rest vertices and morph deltas (`scene::geometry`), triangles,
// materials and lights.

struct DeformVertex {
    position: vec3<f32>,
    morph_base: u32,
    normal: vec3<f32>,
    morph_count: u32,
    uv: vec2<f32>,
    weight_base: u32,
    _padding: u32,
    joints: vec4<u32>,
    weights: vec4<f32>,
}

struct MorphDelta {
    position: vec3<f32>,
    _padding0: f32,
    normal: vec3<f32>,
    _padding1: f32,
}

struct Triangle {
    indices: vec3<u32>,
    material: u32,
}

struct GpuMaterial {
    base_color: vec3<f32>,
    texture: u32,
    specular: vec3<f32>,
    shininess: f32,
    mirror: vec3<f32>,
    transmission: f32,
    emission: vec3<f32>,
    ior: f32,
    double_sided: u32,
    _padding: array<u32, 3>,
}

struct GpuLight {
    position: vec3<f32>,
    kind: u32,
    direction: vec3<f32>,
    range: f32,
    color: vec3<f32>,
    intensity: f32,
    cos_inner: f32,
    cos_outer: f32,
    // A vector, not an array, so the struct may also live in a uniform buffer.
    _padding: vec2<f32>,
}
