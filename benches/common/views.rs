//! The camera-grid benches' scenes (`primary`, `grid_build`): a triangle set and the camera it
//! is seen from, and the projection of that camera for a square image.

use glam::Vec3;
use gridrt::internals::camera_grid::{GpuProjection, PinholeProjection};
use gridrt::internals::reference::TriangleSet;
use gridrt::scene::Scene as RenderScene;

pub struct Scene {
    pub name: String,
    pub set: TriangleSet,
    /// The camera for an image of `size`².
    pub view: View,
}

pub enum View {
    /// Eye and target, 50 degree field of view.
    LookAt(Vec3, Vec3),
    /// The built-in scene's own camera.
    Camera(gridrt::scene::Camera),
}

impl View {
    /// The benches' view of a model: from inside, looking along +x (Sibenik's nave), or from
    /// outside at `distance` times the model's extent, looking at its centre.
    pub fn of_model(tris: &[[Vec3; 3]], inside: bool, distance: f32) -> View {
        let (lo, hi) = tris.iter().flatten().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), &p| (lo.min(p), hi.max(p)),
        );
        let (centre, extent) = ((lo + hi) * 0.5, hi - lo);
        if inside {
            let eye = centre - Vec3::new(0.4 * extent.x, 0.15 * extent.y, 0.0);
            View::LookAt(eye, eye + Vec3::new(1.0, 0.05, 0.0))
        } else {
            let eye = centre + Vec3::new(0.3, 0.25, 1.0).normalize() * extent.length() * distance;
            View::LookAt(eye, centre)
        }
    }

    pub fn projection(&self, size: u32) -> GpuProjection {
        match self {
            View::LookAt(eye, target) => {
                PinholeProjection::look_at(*eye, *target, Vec3::Y, 50f32.to_radians(), size, size)
                    .expect("valid camera")
                    .into()
            }
            View::Camera(camera) => camera
                .with_resolution(size, size)
                .projection()
                .expect("valid camera")
                .into(),
        }
    }
}

/// The built-in scene mid-animation, when the shattering mesh has spread its triangles
/// through the room, seen by its own camera.
pub fn builtin_mid_animation() -> Scene {
    let scene = RenderScene::builtin();
    let time = scene.frame_time(scene.frame_count() / 2);
    let tris = scene.world_triangles(time);
    Scene {
        name: format!("built-in {}k", tris.len() / 1000),
        set: TriangleSet::new(&tris, &vec![true; tris.len()]).expect("one flag per triangle"),
        view: View::Camera(scene.frame_inputs(time).camera),
    }
}
