//! Keyframe sampling and the transform hierarchy that produces each frame's palette,
//! morph weights, camera and lights.

use glam::{Mat4, Quat, Vec3};

use crate::scene::camera::Camera;
use crate::scene::deform::FrameInputs;
use crate::scene::light::{Light, LightKind};

/// How values between two keyframes are found (glTF's sampler interpolation modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// Hold the earlier key's value.
    Step,
    /// Linear blend; rotations use spherical linear interpolation (shortest arc).
    Linear,
    /// Cubic Hermite spline with per-key in/out tangents (glTF CUBICSPLINE).
    CubicSpline,
}

/// A track of keyed values of fixed width (3 for translation/scale, 4 for a quaternion
/// `x, y, z, w`, n for n morph weights). Outside the keyed times the first/last key holds.
#[derive(Debug, Clone, PartialEq)]
pub struct Keyframes {
    times: Vec<f32>,
    /// Per key `width` values, or for CUBICSPLINE `in tangent, value, out tangent`.
    values: Vec<f32>,
    width: usize,
    interpolation: Interpolation,
}

impl Keyframes {
    /// Checks and wraps a track: times finite and strictly increasing, and
    /// `values.len() == times.len() * width` (times 3 for CUBICSPLINE).
    pub fn new(
        times: Vec<f32>,
        values: Vec<f32>,
        width: usize,
        interpolation: Interpolation,
    ) -> Result<Self, String> {
        if times.is_empty() || width == 0 {
            return Err("a track needs at least one key of non-zero width".into());
        }
        if times.iter().any(|t| !t.is_finite()) {
            return Err("key times must be finite".into());
        }
        if times.windows(2).any(|pair| pair[1] <= pair[0]) {
            return Err("key times must increase strictly".into());
        }
        let per_key = match interpolation {
            Interpolation::CubicSpline => 3 * width,
            Interpolation::Step | Interpolation::Linear => width,
        };
        if values.len() != times.len() * per_key {
            return Err(format!(
                "{} keys need {} values, found {}",
                times.len(),
                times.len() * per_key,
                values.len()
            ));
        }
        Ok(Self {
            times,
            values,
            width,
            interpolation,
        })
    }

    /// A track that holds `value` at all times (an empty `value` holds the single value 0).
    pub fn constant(value: &[f32]) -> Self {
        Self {
            times: vec![0.0],
            values: if value.is_empty() {
                vec![0.0]
            } else {
                value.to_vec()
            },
            width: value.len().max(1),
            interpolation: Interpolation::Step,
        }
    }

    /// Time of the first and of the last key.
    pub fn time_range(&self) -> (f32, f32) {
        (self.times[0], self.times[self.times.len() - 1])
    }

    /// Whether the track has more than one key (so it changes over time).
    pub fn is_animated(&self) -> bool {
        self.times.len() > 1
    }

    /// The value at `time`, blending linearly between keys (for LINEAR).
    pub fn sample(&self, time: f32) -> Vec<f32> {
        self.sample_with(time, |a, b, s, out| {
            for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
                *o = a + (b - a) * s;
            }
        })
    }

    /// The value at `time` as a unit quaternion (`x, y, z, w`): LINEAR uses slerp along the
    /// shorter arc; CUBICSPLINE results are normalised, as glTF prescribes.
    pub fn sample_rotation(&self, time: f32) -> Quat {
        // Quantised (normalised-integer) keys are only nearly unit length; slerp needs unit.
        let unit = |q: Quat| {
            if q.length_squared() > 0.0 {
                q.normalize()
            } else {
                q
            }
        };
        let raw = self.sample_with(time, |a, b, s, out| {
            let q0 = unit(quat_from(a));
            let mut q1 = unit(quat_from(b));
            if q0.dot(q1) < 0.0 {
                q1 = -q1;
            }
            out.copy_from_slice(&q0.slerp(q1, s).to_array());
        });
        let q = quat_from(&raw);
        if q.length_squared() > 0.0 && q.is_finite() {
            q.normalize()
        } else {
            Quat::IDENTITY
        }
    }

    /// Samples with `blend(a, b, s, out)` for LINEAR segments; STEP and CUBICSPLINE are fixed.
    fn sample_with(&self, time: f32, blend: impl Fn(&[f32], &[f32], f32, &mut [f32])) -> Vec<f32> {
        let last = self.times.len() - 1;
        // NaN time compares false everywhere: treat it as the start rather than index badly.
        if time.is_nan() || time <= self.times[0] {
            return self.key_value(0).to_vec();
        }
        if time >= self.times[last] {
            return self.key_value(last).to_vec();
        }
        let key = self.times.partition_point(|&t| t <= time) - 1;
        let (t0, t1) = (self.times[key], self.times[key + 1]);
        let s = (time - t0) / (t1 - t0);
        let mut out = vec![0.0; self.width];
        match self.interpolation {
            Interpolation::Step => out.copy_from_slice(self.key_value(key)),
            Interpolation::Linear => {
                blend(self.key_value(key), self.key_value(key + 1), s, &mut out)
            }
            Interpolation::CubicSpline => {
                let w = self.width;
                let span = t1 - t0;
                let (s2, s3) = (s * s, s * s * s);
                let v0 = self.key_value(key);
                let out_tangent0 = &self.values[(3 * key + 2) * w..(3 * key + 3) * w];
                let v1 = self.key_value(key + 1);
                let in_tangent1 = &self.values[(3 * key + 3) * w..(3 * key + 4) * w];
                for c in 0..w {
                    out[c] = (2.0 * s3 - 3.0 * s2 + 1.0) * v0[c]
                        + (s3 - 2.0 * s2 + s) * span * out_tangent0[c]
                        + (-2.0 * s3 + 3.0 * s2) * v1[c]
                        + (s3 - s2) * span * in_tangent1[c];
                }
            }
        }
        out
    }

    fn key_value(&self, key: usize) -> &[f32] {
        let w = self.width;
        let start = match self.interpolation {
            Interpolation::CubicSpline => (3 * key + 1) * w,
            Interpolation::Step | Interpolation::Linear => key * w,
        };
        &self.values[start..start + w]
    }
}

fn quat_from(values: &[f32]) -> Quat {
    match values {
        [x, y, z, w, ..] => Quat::from_xyzw(*x, *y, *z, *w),
        _ => Quat::IDENTITY,
    }
}

fn vec3_from(values: &[f32]) -> Vec3 {
    match values {
        [x, y, z, ..] => Vec3::new(*x, *y, *z),
        _ => Vec3::ZERO,
    }
}

/// Rotation from Euler angles in degrees, applied about x, then y, then z (`Rz · Ry · Rx`).
pub fn rotation_from_euler_degrees(degrees: Vec3) -> Quat {
    let radians = degrees * (std::f32::consts::PI / 180.0);
    Quat::from_rotation_z(radians.z)
        * Quat::from_rotation_y(radians.y)
        * Quat::from_rotation_x(radians.x)
}

/// A transform node. Nodes are stored parents first, so one forward pass computes world
/// matrices.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RigNode {
    pub parent: Option<usize>,
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl RigNode {
    /// A node with the identity transform.
    pub fn identity(parent: Option<usize>) -> Self {
        Self {
            parent,
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        }
    }
}

/// What an animation channel drives.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum ChannelTarget {
    Translation,
    Rotation,
    Scale,
    /// Rotation given as Euler degrees (TOML), blended linearly per angle so that a spin
    /// through 360° is possible.
    EulerDegrees,
    /// `count` morph weights starting at `base` in `FrameInputs::morph_weights`.
    MorphWeights {
        base: usize,
        count: usize,
    },
}

/// One animated property of one node.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Channel {
    pub node: usize,
    pub target: ChannelTarget,
    pub keys: Keyframes,
}

/// A triangle of a fracturing mesh that, from `release_time` on, flies on its own ballistic
/// path and spins until its centroid reaches `floor_height`, where it comes to rest.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Fragment {
    /// Centroid in the parent node's space.
    pub centroid: Vec3,
    /// Initial world velocity, units/s.
    pub velocity: Vec3,
    /// Unit spin axis, world space.
    pub spin_axis: Vec3,
    /// Spin rate, radians/s.
    pub spin_rate: f32,
    pub release_time: f32,
    /// Downward acceleration, units/s².
    pub gravity: f32,
    pub floor_height: f32,
}

impl Fragment {
    /// The fragment's palette matrix given its parent's world matrix.
    pub fn matrix(&self, time: f32, parent_world: Mat4) -> Mat4 {
        let centroid = parent_world.transform_point3(self.centroid);
        // Positive root of centroid.y + v.y τ - g τ²/2 = floor.
        let drop = (centroid.y - self.floor_height).max(0.0);
        let landing = if self.gravity > 0.0 {
            (self.velocity.y
                + (self.velocity.y * self.velocity.y + 2.0 * self.gravity * drop).sqrt())
                / self.gravity
        } else {
            f32::INFINITY
        };
        let flight = (time - self.release_time).clamp(0.0, landing);
        let position = centroid + self.velocity * flight
            - Vec3::new(0.0, 0.5 * self.gravity * flight * flight, 0.0);
        Mat4::from_translation(position)
            * Mat4::from_axis_angle(self.spin_axis, self.spin_rate * flight)
            * Mat4::from_translation(-centroid)
            * parent_world
    }
}

/// How one palette slot is computed each frame.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PaletteSource {
    /// The node's world matrix (rigid meshes).
    Node(usize),
    /// `world(joint) · inverse_bind` (skinned meshes).
    Joint { node: usize, inverse_bind: Mat4 },
    /// A fracture fragment whose parent is the node.
    Fragment { node: usize, fragment: Fragment },
}

/// A camera over time.
// A scene holds a handful of these; boxing the larger variant would only add indirection.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum CameraSource {
    /// A glTF camera on a node: eye at the node, looking down its -z, up its +y.
    Node {
        node: usize,
        fov_y_degrees: f32,
        width: u32,
        height: u32,
    },
    /// Keyed eye, target, up (3 values each) and vertical fov in degrees (1 value).
    Keyed {
        eye: Keyframes,
        target: Keyframes,
        up: Keyframes,
        fov_y_degrees: Keyframes,
        width: u32,
        height: u32,
    },
}

/// A light over time.
// A scene holds a handful of these; boxing the larger variant would only add indirection.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum LightSource {
    /// A glTF light on a node: at the node, pointing down its -z.
    Node { node: usize, light: Light },
    /// Keyed position, direction, colour (3 values) and intensity (1 value).
    Keyed {
        name: String,
        kind: LightKind,
        position: Keyframes,
        direction: Keyframes,
        color: Keyframes,
        intensity: Keyframes,
        range: Option<f32>,
    },
}

/// The whole animated state of a scene: nodes, the channels that drive them, and how the
/// palette, morph weights, cameras and lights derive from them.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Rig {
    pub nodes: Vec<RigNode>,
    pub channels: Vec<Channel>,
    pub palette: Vec<PaletteSource>,
    /// Rest morph weights, overwritten by weight channels.
    pub default_weights: Vec<f32>,
    pub cameras: Vec<CameraSource>,
    pub lights: Vec<LightSource>,
}

impl Rig {
    /// Adds a node; its parent must already exist.
    pub fn add_node(&mut self, node: RigNode) -> usize {
        debug_assert!(node.parent.map_or(true, |p| p < self.nodes.len()));
        self.nodes.push(node);
        self.nodes.len() - 1
    }

    /// The world matrix of `node` in its rest pose (its own and its ancestors' TRS, before
    /// any animation).
    pub fn rest_world(&self, node: usize) -> Mat4 {
        let mut world = Mat4::IDENTITY;
        let mut current = Some(node);
        while let Some(index) = current {
            let n = &self.nodes[index];
            world =
                Mat4::from_scale_rotation_translation(n.scale, n.rotation, n.translation) * world;
            current = n.parent;
        }
        world
    }

    /// Adds a palette slot and returns its index.
    pub fn add_palette(&mut self, source: PaletteSource) -> u32 {
        self.palette.push(source);
        (self.palette.len() - 1) as u32
    }

    /// Reserves morph weights initialised to `defaults`; returns the first index.
    pub fn add_weights(&mut self, defaults: &[f32]) -> u32 {
        let base = self.default_weights.len();
        self.default_weights.extend_from_slice(defaults);
        base as u32
    }

    /// Earliest and latest key time over everything animated, if anything is.
    pub fn key_time_range(&self) -> Option<(f32, f32)> {
        let mut tracks: Vec<&Keyframes> = self.channels.iter().map(|c| &c.keys).collect();
        for camera in &self.cameras {
            if let CameraSource::Keyed {
                eye,
                target,
                up,
                fov_y_degrees,
                ..
            } = camera
            {
                tracks.extend([eye, target, up, fov_y_degrees]);
            }
        }
        for light in &self.lights {
            if let LightSource::Keyed {
                position,
                direction,
                color,
                intensity,
                ..
            } = light
            {
                tracks.extend([position, direction, color, intensity]);
            }
        }
        tracks
            .into_iter()
            .filter(|t| t.is_animated())
            .map(Keyframes::time_range)
            .reduce(|(a0, a1), (b0, b1)| (a0.min(b0), a1.max(b1)))
    }

    /// World matrices of all nodes and the morph weights at `time`.
    fn pose(&self, time: f32) -> (Vec<Mat4>, Vec<f32>) {
        let mut locals = self.nodes.clone();
        let mut weights = self.default_weights.clone();
        for channel in &self.channels {
            let Some(node) = locals.get_mut(channel.node) else {
                continue;
            };
            match &channel.target {
                ChannelTarget::Translation => {
                    node.translation = vec3_from(&channel.keys.sample(time))
                }
                ChannelTarget::Rotation => node.rotation = channel.keys.sample_rotation(time),
                ChannelTarget::Scale => node.scale = vec3_from(&channel.keys.sample(time)),
                ChannelTarget::EulerDegrees => {
                    node.rotation =
                        rotation_from_euler_degrees(vec3_from(&channel.keys.sample(time)))
                }
                ChannelTarget::MorphWeights { base, count } => {
                    let sampled = channel.keys.sample(time);
                    if let Some(slots) = weights.get_mut(*base..base + count) {
                        for (slot, value) in slots.iter_mut().zip(sampled) {
                            *slot = value;
                        }
                    }
                }
            }
        }
        let mut world: Vec<Mat4> = Vec::with_capacity(locals.len());
        for node in &locals {
            let local =
                Mat4::from_scale_rotation_translation(node.scale, node.rotation, node.translation);
            let parent = node
                .parent
                .and_then(|p| world.get(p))
                .copied()
                .unwrap_or(Mat4::IDENTITY);
            world.push(parent * local);
        }
        (world, weights)
    }

    /// Samples everything at `time`. The first camera is the scene camera.
    pub fn evaluate(&self, time: f32, fallback_camera: Camera) -> FrameInputs {
        let (world, morph_weights) = self.pose(time);
        let world_of = |node: usize| world.get(node).copied().unwrap_or(Mat4::IDENTITY);
        let palette = self
            .palette
            .iter()
            .map(|source| match source {
                PaletteSource::Node(node) => world_of(*node),
                PaletteSource::Joint { node, inverse_bind } => world_of(*node) * *inverse_bind,
                PaletteSource::Fragment { node, fragment } => {
                    fragment.matrix(time, world_of(*node))
                }
            })
            .collect();
        let camera = self
            .cameras
            .first()
            .map_or(fallback_camera, |source| match source {
                CameraSource::Node {
                    node,
                    fov_y_degrees,
                    width,
                    height,
                } => {
                    let matrix = world_of(*node);
                    let eye = matrix.transform_point3(Vec3::ZERO);
                    Camera {
                        eye,
                        target: eye + matrix.transform_vector3(Vec3::NEG_Z).normalize_or_zero(),
                        up: matrix.transform_vector3(Vec3::Y).normalize_or_zero(),
                        fov_y_degrees: *fov_y_degrees,
                        width: *width,
                        height: *height,
                    }
                }
                CameraSource::Keyed {
                    eye,
                    target,
                    up,
                    fov_y_degrees,
                    width,
                    height,
                } => Camera {
                    eye: vec3_from(&eye.sample(time)),
                    target: vec3_from(&target.sample(time)),
                    up: vec3_from(&up.sample(time)),
                    fov_y_degrees: fov_y_degrees.sample(time)[0],
                    width: *width,
                    height: *height,
                },
            });
        let lights = self
            .lights
            .iter()
            .map(|source| match source {
                LightSource::Node { node, light } => {
                    let matrix = world_of(*node);
                    Light {
                        position: matrix.transform_point3(Vec3::ZERO),
                        direction: matrix.transform_vector3(Vec3::NEG_Z).normalize_or_zero(),
                        ..light.clone()
                    }
                }
                LightSource::Keyed {
                    name,
                    kind,
                    position,
                    direction,
                    color,
                    intensity,
                    range,
                } => Light {
                    name: name.clone(),
                    kind: *kind,
                    position: vec3_from(&position.sample(time)),
                    direction: vec3_from(&direction.sample(time)).normalize_or_zero(),
                    color: vec3_from(&color.sample(time)).to_array(),
                    intensity: intensity.sample(time)[0],
                    range: *range,
                },
            })
            .collect();
        FrameInputs {
            time,
            palette,
            morph_weights,
            camera,
            lights,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn linear_translation_matches_hand_values() {
        let keys = Keyframes::new(
            vec![0.0, 2.0, 4.0],
            vec![0.0, 0.0, 0.0, 2.0, 4.0, 6.0, 2.0, 4.0, 10.0],
            3,
            Interpolation::Linear,
        )
        .unwrap();
        assert!(close(&keys.sample(1.0), &[1.0, 2.0, 3.0]));
        assert!(close(&keys.sample(3.0), &[2.0, 4.0, 8.0]));
        // Clamped outside the keyed range.
        assert!(close(&keys.sample(-1.0), &[0.0, 0.0, 0.0]));
        assert!(close(&keys.sample(9.0), &[2.0, 4.0, 10.0]));
        assert!(close(&keys.sample(f32::NAN), &[0.0, 0.0, 0.0]));
    }

    #[test]
    fn step_holds_the_earlier_key() {
        let keys = Keyframes::new(vec![0.0, 1.0], vec![5.0, 7.0], 1, Interpolation::Step).unwrap();
        assert!(close(&keys.sample(0.99), &[5.0]));
        assert!(close(&keys.sample(1.0), &[7.0]));
    }

    #[test]
    fn linear_rotation_slerps_along_the_short_arc() {
        // 0° to 90° about z: halfway is 45° about z.
        let q1 = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let mut values = Quat::IDENTITY.to_array().to_vec();
        // Store the end key negated: the short arc must still be taken.
        values.extend((-q1).to_array());
        let keys = Keyframes::new(vec![0.0, 1.0], values, 4, Interpolation::Linear).unwrap();
        let halfway = keys.sample_rotation(0.5);
        let expected = Quat::from_rotation_z(std::f32::consts::FRAC_PI_4);
        assert!(halfway.dot(expected).abs() > 1.0 - 1e-6);
        // A quarter of the way: 22.5°.
        let quarter = keys.sample_rotation(0.25);
        assert!(
            quarter
                .dot(Quat::from_rotation_z(std::f32::consts::PI / 8.0))
                .abs()
                > 1.0 - 1e-6
        );
    }

    #[test]
    fn cubic_spline_matches_hermite_by_hand() {
        // Keys at t=0 (v=0, out=1) and t=2 (v=4, in=0); s = 0.5 at t = 1:
        // p = (2s³-3s²+1)·0 + (s³-2s²+s)·2·1 + (-2s³+3s²)·4 + (s³-s²)·2·0
        //   = 0.125·2 + 0.5·4 = 2.25
        let values = vec![
            9.0, 0.0, 1.0, // key 0: in (ignored), value, out
            0.0, 4.0, 9.0, // key 1: in, value, out (ignored)
        ];
        let keys = Keyframes::new(vec![0.0, 2.0], values, 1, Interpolation::CubicSpline).unwrap();
        assert!(close(&keys.sample(1.0), &[2.25]));
        assert!(close(&keys.sample(0.0), &[0.0]));
        assert!(close(&keys.sample(2.0), &[4.0]));
    }

    #[test]
    fn cubic_spline_weights_have_two_components() {
        // Zero tangents: p(s) = v0 + (v1 - v0)(3s² - 2s³); at s = 0.25: 0.15625.
        let values = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0];
        let keys = Keyframes::new(vec![0.0, 1.0], values, 2, Interpolation::CubicSpline).unwrap();
        assert!(close(&keys.sample(0.25), &[0.15625, 1.0 - 0.15625]));
    }

    #[test]
    fn bad_tracks_are_rejected() {
        assert!(Keyframes::new(vec![1.0, 1.0], vec![0.0, 0.0], 1, Interpolation::Linear).is_err());
        assert!(Keyframes::new(vec![0.0], vec![0.0, 0.0], 1, Interpolation::Linear).is_err());
        assert!(Keyframes::new(vec![0.0], vec![0.0], 1, Interpolation::CubicSpline).is_err());
        assert!(Keyframes::new(vec![f32::NAN], vec![0.0], 1, Interpolation::Step).is_err());
    }

    #[test]
    fn parent_transforms_compose_and_joints_apply_inverse_bind() {
        let mut rig = Rig::default();
        let root = rig.add_node(RigNode {
            translation: Vec3::new(1.0, 0.0, 0.0),
            ..RigNode::identity(None)
        });
        let child = rig.add_node(RigNode {
            translation: Vec3::new(0.0, 2.0, 0.0),
            ..RigNode::identity(Some(root))
        });
        rig.channels.push(Channel {
            node: root,
            target: ChannelTarget::Translation,
            keys: Keyframes::new(
                vec![0.0, 1.0],
                vec![1.0, 0.0, 0.0, 3.0, 0.0, 0.0],
                3,
                Interpolation::Linear,
            )
            .unwrap(),
        });
        rig.add_palette(PaletteSource::Node(child));
        rig.add_palette(PaletteSource::Joint {
            node: child,
            inverse_bind: Mat4::from_translation(Vec3::new(-1.0, -2.0, 0.0)),
        });
        let camera = Camera {
            eye: Vec3::Z,
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 45.0,
            width: 1,
            height: 1,
        };
        let frame = rig.evaluate(0.5, camera);
        // Root at x = 2 halfway; child adds y = 2.
        assert!(close(
            &frame.palette[0].transform_point3(Vec3::ZERO).to_array(),
            &[2.0, 2.0, 0.0]
        ));
        // The bind pose (1, 2, 0) maps to the origin, then follows the joint: (2, 2, 0) + 0.
        assert!(close(
            &frame.palette[1]
                .transform_point3(Vec3::new(1.0, 2.0, 0.0))
                .to_array(),
            &[2.0, 2.0, 0.0]
        ));
        assert_eq!(rig.key_time_range(), Some((0.0, 1.0)));
    }

    #[test]
    fn fragments_fly_ballistically_and_rest_on_the_floor() {
        let fragment = Fragment {
            centroid: Vec3::new(0.0, 2.0, 0.0),
            velocity: Vec3::new(1.0, 0.0, 0.0),
            spin_axis: Vec3::Y,
            spin_rate: 0.0,
            release_time: 1.0,
            gravity: 4.0,
            floor_height: 0.0,
        };
        let at = |t: f32| {
            fragment
                .matrix(t, Mat4::IDENTITY)
                .transform_point3(Vec3::new(0.0, 2.0, 0.0))
        };
        assert!(close(&at(0.5).to_array(), &[0.0, 2.0, 0.0]));
        // τ = 0.5: x = 0.5, y = 2 - 0.5·4·0.25 = 1.5.
        assert!(close(&at(1.5).to_array(), &[0.5, 1.5, 0.0]));
        // Lands at τ = 1 (2 - 2τ² = 0), then rests at x = 1.
        assert!(close(&at(5.0).to_array(), &[1.0, 0.0, 0.0]));
    }
}
