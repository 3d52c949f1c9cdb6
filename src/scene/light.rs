//! Punctual lights and their GPU-facing plain-data form.

use glam::Vec3;

/// Whether a light shines in all directions or in a cone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// Shines equally in all directions.
    Point,
    /// Shines in a cone around `Light::direction`.
    Spot {
        /// Half-angle, radians, inside which the light is at full strength.
        inner_cone: f32,
        /// Half-angle, radians, outside which the light is dark.
        outer_cone: f32,
    },
}

/// A point or spot light, in world space, at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Light {
    /// Name from the source file (or a generated one).
    pub name: String,
    /// Point or spot, with the cone angles.
    pub kind: LightKind,
    /// World position.
    pub position: Vec3,
    /// Unit direction the light points to (used by spot lights).
    pub direction: Vec3,
    /// Linear RGB colour.
    pub color: [f32; 3],
    /// Luminous intensity in candela (glTF units); the renderer divides by distance².
    pub intensity: f32,
    /// Distance beyond which the light has no effect; `None` is unlimited.
    pub range: Option<f32>,
}

/// A light as the GPU reads it: 64 bytes, laid out like the WGSL struct
/// `{ position: vec3<f32>, kind: u32, direction: vec3<f32>, range: f32, color: vec3<f32>,
/// intensity: f32, cos_inner: f32, cos_outer: f32, _padding: vec2<f32> }`.
#[repr(C)]
#[derive(Debug, Default, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuLight {
    /// World position.
    pub position: [f32; 3],
    /// [`GpuLight::POINT`] or [`GpuLight::SPOT`].
    pub kind: u32,
    /// Unit direction.
    pub direction: [f32; 3],
    /// Range, or 0 for unlimited.
    pub range: f32,
    /// Linear RGB colour.
    pub color: [f32; 3],
    /// Intensity, candela.
    pub intensity: f32,
    /// Cosine of the inner cone half-angle (-1 for point lights, i.e. everywhere full).
    pub cos_inner: f32,
    /// Cosine of the outer cone half-angle (-1 for point lights).
    pub cos_outer: f32,
    /// Rounds the struct to WGSL's 16-byte alignment.
    pub _padding: [f32; 2],
}

impl GpuLight {
    /// `kind` of a point light.
    pub const POINT: u32 = 0;
    /// `kind` of a spot light.
    pub const SPOT: u32 = 1;
}

impl Light {
    /// The plain-data form the GPU mirrors.
    pub fn to_gpu(&self) -> GpuLight {
        let (kind, cos_inner, cos_outer) = match self.kind {
            LightKind::Point => (GpuLight::POINT, -1.0, -1.0),
            LightKind::Spot {
                inner_cone,
                outer_cone,
            } => (GpuLight::SPOT, inner_cone.cos(), outer_cone.cos()),
        };
        GpuLight {
            position: self.position.to_array(),
            kind,
            direction: self.direction.to_array(),
            range: self.range.unwrap_or(0.0),
            color: self.color,
            intensity: self.intensity,
            cos_inner,
            cos_outer,
            _padding: [0.0; 2],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpu_light_is_64_bytes_and_carries_cone_cosines() {
        assert_eq!(std::mem::size_of::<GpuLight>(), 64);
        let light = Light {
            name: "spot".into(),
            kind: LightKind::Spot {
                inner_cone: 0.0,
                outer_cone: std::f32::consts::FRAC_PI_2,
            },
            position: Vec3::ONE,
            direction: Vec3::NEG_Y,
            color: [1.0, 0.5, 0.25],
            intensity: 10.0,
            range: None,
        };
        let gpu = light.to_gpu();
        assert_eq!(gpu.kind, GpuLight::SPOT);
        assert!((gpu.cos_inner - 1.0).abs() < 1e-6);
        assert!(gpu.cos_outer.abs() < 1e-6);
        assert_eq!(gpu.range, 0.0);
    }
}
