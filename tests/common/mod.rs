//! Shared test helpers: one GPU per test binary, seeded data, garbage-filled buffers, scratch
//! directories.
#![allow(dead_code)]

pub mod bounces;
pub mod hits;
mod scratch_dir;
pub mod shadows;

// Not every test binary makes scratch directories.
#[allow(unused_imports)]
pub use scratch_dir::ScratchDir;

use std::sync::OnceLock;

use gridrt::Gpu;
use rand::{Rng, SeedableRng};

/// The test GPU (lavapipe in CI), created once.
pub fn gpu() -> &'static Gpu {
    static GPU: OnceLock<Gpu> = OnceLock::new();
    GPU.get_or_init(|| {
        let gpu = Gpu::new().unwrap_or_else(|e| panic!("tests need a GPU adapter: {e}"));
        eprintln!("test adapter: {}", gpu.describe());
        gpu
    })
}

/// A seeded RNG, so failures reproduce.
pub fn rng(seed: u64) -> rand::rngs::StdRng {
    rand::rngs::StdRng::seed_from_u64(seed)
}

/// `len` random u32 below `bound` (all 32 bits when `bound` is 0).
pub fn random_u32(seed: u64, len: usize, bound: u32) -> Vec<u32> {
    let mut r = rng(seed);
    (0..len)
        .map(|_| {
            if bound == 0 {
                r.random()
            } else {
                r.random_range(0..bound)
            }
        })
        .collect()
}

/// Overwrites every byte of `buffer` with seeded garbage.
pub fn fill_garbage(buffer: &wgpu::Buffer, seed: u64) {
    let words = random_u32(seed, (buffer.size() / 4) as usize, 0);
    gpu()
        .queue
        .write_buffer(buffer, 0, bytemuck::cast_slice(&words));
}

/// A storage buffer of `words` u32 filled with garbage, so nothing relies on zeroed memory.
pub fn garbage_buffer(words: usize, seed: u64) -> wgpu::Buffer {
    gpu()
        .upload(
            "garbage",
            &random_u32(seed ^ 0xdead_beef, words.max(1), 0),
            wgpu::BufferUsages::empty(),
        )
        .expect("allocate test buffer")
}

/// A one-word buffer holding `len`.
pub fn len_buffer(len: usize) -> wgpu::Buffer {
    gpu()
        .upload("len", &[len as u32], wgpu::BufferUsages::empty())
        .expect("allocate len")
}

/// Records `f` into one compute pass, submits it and waits.
pub fn run_pass(f: impl FnOnce(&mut wgpu::ComputePass<'_>)) {
    let gpu = gpu();
    let mut encoder = gpu.encoder("test");
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        f(&mut pass);
    }
    gpu.submit_and_wait(encoder).expect("GPU work finishes");
}

/// Reads `count` u32 back.
pub fn read_u32(buffer: &wgpu::Buffer, count: usize) -> Vec<u32> {
    gpu().read_buffer(buffer, count).expect("readback")
}

/// A camera grid's sorted pairs as (cell key, triangle), the keys from its `cell_count`
/// cell ranges (the grid lists each cell's triangles there); with `id_order` each cell's
/// triangles put in id order, the CPU model's (the counting sort places them in scheduling
/// order).
pub fn read_cell_pairs(
    grid: &gridrt::internals::camera_grid::GpuCameraGrid,
    cell_count: usize,
    pair_count: usize,
    id_order: bool,
) -> Vec<(u32, u32)> {
    let ranges = read_u32(grid.cell_ranges(), 2 * cell_count);
    let mut triangles = read_u32(grid.pair_triangles(), pair_count);
    let mut pairs = Vec::with_capacity(pair_count);
    for (key, range) in ranges.chunks(2).enumerate() {
        let cell = &mut triangles[range[0] as usize..range[1] as usize];
        if id_order {
            cell.sort_unstable();
        }
        pairs.extend(cell.iter().map(|&t| (key as u32, t)));
    }
    pairs
}

/// The first index where two sequences differ, for short failure messages.
pub fn first_mismatch(a: &[u32], b: &[u32]) -> Option<(usize, u32, u32)> {
    a.iter()
        .zip(b)
        .enumerate()
        .find(|(_, (x, y))| x != y)
        .map(|(i, (x, y))| (i, *x, *y))
}

/// `count` random triangles of about `size` around the unit cube, every other one
/// double-sided (seeded, so failures reproduce).
pub fn random_soup(
    seed: u64,
    count: usize,
    size: f32,
) -> gridrt::internals::reference::TriangleSet {
    let mut r = rng(seed);
    let mut point = |scale: f32| {
        glam::Vec3::new(
            r.random_range(-scale..=scale),
            r.random_range(-scale..=scale),
            r.random_range(-scale..=scale),
        )
    };
    let triangles: Vec<[glam::Vec3; 3]> = (0..count)
        .map(|_| {
            let c = point(1.0);
            [c + point(size), c + point(size), c + point(size)]
        })
        .collect();
    let flags: Vec<bool> = (0..count).map(|i| i % 2 == 0).collect();
    gridrt::internals::reference::TriangleSet::new(&triangles, &flags).unwrap()
}
