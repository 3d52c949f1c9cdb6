//! Seeded scene and ray generators shared by the reference and camera-grid tests.

use super::TriangleSet;
use glam::Vec3;
use rand::Rng;

/// A point uniform in the cube `[-r, r]^3`.
pub(crate) fn random_in_cube(rng: &mut impl Rng, r: f32) -> Vec3 {
    Vec3::new(
        rng.random_range(-r..=r),
        rng.random_range(-r..=r),
        rng.random_range(-r..=r),
    )
}

/// `count` triangles with centres in `[-1, 1]^3` and corners within `size` of
/// the centre; about half are double-sided.
pub(crate) fn random_soup(rng: &mut impl Rng, count: usize, size: f32) -> TriangleSet {
    let triangles: Vec<[Vec3; 3]> = (0..count)
        .map(|_| {
            let c = random_in_cube(rng, 1.0);
            [
                c + random_in_cube(rng, size),
                c + random_in_cube(rng, size),
                c + random_in_cube(rng, size),
            ]
        })
        .collect();
    let flags: Vec<bool> = (0..count).map(|_| rng.random_bool(0.5)).collect();
    TriangleSet::new(&triangles, &flags).expect("one flag per triangle")
}

/// A ray that either starts outside `[-1, 1]^3` and aims into it, or starts
/// inside it in a random direction; directions are not normalised.
pub(crate) fn random_ray(rng: &mut impl Rng) -> (Vec3, Vec3) {
    if rng.random_bool(0.5) {
        let o = random_in_cube(rng, 1.0).normalize_or(Vec3::X) * 3.0;
        (o, random_in_cube(rng, 1.0) - o)
    } else {
        (
            random_in_cube(rng, 1.0),
            random_in_cube(rng, 1.0).normalize_or(Vec3::Y) * rng.random_range(0.1..10.0),
        )
    }
}
