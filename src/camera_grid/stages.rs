//! The grid build's data-parallel stages, one function per GPU kernel.
//!
//! `count_pairs` → `exclusive_scan` → `emit_pairs` → `sort_pairs_by_cell` (whose scan of
//! the cell counts is the cell ranges). Each is a plain loop over independent items (one
//! triangle, one pair) with the integer math the compute shaders use. The
//! functions are crate-internal (they trust their inputs to come from the
//! previous stage); their outputs are public through [`super::CameraGrid`].

use super::CameraGridError;
use bytemuck::{Pod, Zeroable};

/// Grid resolution: screen tiles and depth slices per tile.
///
/// Made only by the grid build, which checks that the cell count fits u32.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridDims {
    pub(crate) tiles_x: u32,
    pub(crate) tiles_y: u32,
    pub(crate) slices: u32,
}

impl GridDims {
    /// Tiles across the screen.
    pub fn tiles_x(&self) -> u32 {
        self.tiles_x
    }

    /// Tiles down the screen.
    pub fn tiles_y(&self) -> u32 {
        self.tiles_y
    }

    /// Depth slices per tile.
    pub fn slices(&self) -> u32 {
        self.slices
    }

    /// Number of cells, `tiles_x · tiles_y · slices`.
    pub fn cell_count(&self) -> u32 {
        self.tiles_x * self.tiles_y * self.slices
    }

    /// Cell key `(tile_y · tiles_x + tile_x) · slices + slice`: tile-major, so
    /// one tile's slices are contiguous, front to back.
    pub fn cell_key(&self, tile_x: u32, tile_y: u32, slice: u32) -> u32 {
        (tile_y * self.tiles_x + tile_x) * self.slices + slice
    }
}

/// Inclusive tile and slice ranges one triangle is binned into (first <= last,
/// within the grid: made only by the grid build).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellSpan {
    pub(crate) tile_x: [u32; 2],
    pub(crate) tile_y: [u32; 2],
    pub(crate) slice: [u32; 2],
}

impl CellSpan {
    /// First and last tile column.
    pub fn tile_x(&self) -> [u32; 2] {
        self.tile_x
    }

    /// First and last tile row.
    pub fn tile_y(&self) -> [u32; 2] {
        self.tile_y
    }

    /// First and last slice (front to back).
    pub fn slice(&self) -> [u32; 2] {
        self.slice
    }

    /// Number of cells covered (fits u32 because the grid's cell count does).
    pub fn cell_count(&self) -> u32 {
        self.tile_count() * (self.slice[1] - self.slice[0] + 1)
    }

    /// Number of tiles covered: the triangle's pairs, one per tile, in its first slice there
    /// (see `emit_pairs`).
    pub fn tile_count(&self) -> u32 {
        (self.tile_x[1] - self.tile_x[0] + 1) * (self.tile_y[1] - self.tile_y[0] + 1)
    }
}

/// One (cell, triangle) entry of the grid, as stored in the GPU pair buffer.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct CellPair {
    /// Cell key, see [`GridDims::cell_key`].
    pub key: u32,
    /// Triangle id.
    pub triangle: u32,
}

/// Half-open range `[start, end)` of a cell's pairs in the sorted pair list.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct CellRange {
    /// Index of the cell's first pair.
    pub start: u32,
    /// One past the cell's last pair (`start == end` for an empty cell).
    pub end: u32,
}

/// Stage 1: number of pairs each triangle emits, one per tile of its span (0 for culled
/// triangles).
pub(crate) fn count_pairs(spans: &[Option<CellSpan>]) -> Vec<u32> {
    spans
        .iter()
        .map(|span| span.map_or(0, |s| s.tile_count()))
        .collect()
}

/// Stage 2: exclusive prefix sum of the counts: each triangle's first output
/// slot, and the total. The total must fit u32 (GPU pair buffer index).
pub(crate) fn exclusive_scan(counts: &[u32]) -> Result<(Vec<u32>, u32), CameraGridError> {
    let mut offsets = Vec::with_capacity(counts.len());
    let mut total: u64 = 0;
    for &count in counts {
        offsets.push(total as u32);
        total += count as u64;
        if total > u32::MAX as u64 {
            return Err(CameraGridError::TooManyPairs { pairs: total });
        }
    }
    Ok((offsets, total as u32))
}

/// Stage 3: every triangle writes its pairs from its offset on, looping tile row, tile
/// column (so its pairs come out in key order), one pair per tile, in the first slice of its
/// span. A ray never leaves its tile's column of cells and walks it front to back, so a
/// triangle reaching several slices of a tile is tested once, in its first one: a hit found
/// there but lying in a later slice is kept and is not final until that slice has been
/// searched, so every nearer triangle (listed in a slice no later than its nearest depth) is
/// still tested first. Listing it in every slice tested it once per slice instead.
pub(crate) fn emit_pairs(
    spans: &[Option<CellSpan>],
    offsets: &[u32],
    total: u32,
    dims: GridDims,
) -> Vec<CellPair> {
    let mut pairs = vec![CellPair::zeroed(); total as usize];
    for (triangle, span) in spans.iter().enumerate() {
        let Some(span) = span else { continue };
        let mut slot = offsets[triangle] as usize;
        for tile_y in span.tile_y[0]..=span.tile_y[1] {
            for tile_x in span.tile_x[0]..=span.tile_x[1] {
                pairs[slot] = CellPair {
                    key: dims.cell_key(tile_x, tile_y, span.slice[0]),
                    triangle: triangle as u32,
                };
                slot += 1;
            }
        }
    }
    pairs
}

/// Stage 4: counting sort by cell, as the GPU does it: per-cell counts (the GPU's
/// `count_cells` adds them atomically, walking each triangle's tiles as `emit_pairs` does),
/// their exclusive scan, which is every cell's `[start, end)` range directly (an empty cell's
/// range is empty, at its successor's start), and a placement of each pair at its cell's
/// cursor, which starts at the cell's start. Here the pairs come in emission order, so ids
/// stay ascending within a cell (one pair per triangle and cell): this is the GPU's order in
/// frames that sort stably (the GPU then emits in pair order and radix-sorts), and in the
/// others the GPU's cells hold the same triangles in scheduling order (`GpuCameraGrid` docs).
pub(crate) fn sort_pairs_by_cell(
    pairs: &[CellPair],
    cell_count: u32,
) -> (Vec<CellPair>, Vec<CellRange>) {
    let mut ranges = vec![CellRange::default(); cell_count as usize];
    for p in pairs {
        ranges[p.key as usize].end += 1;
    }
    // The pair total fits u32 (`exclusive_scan`), so no sum overflows.
    let mut sum = 0;
    for r in ranges.iter_mut() {
        let count = r.end;
        *r = CellRange {
            start: sum,
            end: sum + count,
        };
        sum += count;
    }
    let mut cursors: Vec<u32> = ranges.iter().map(|r| r.start).collect();
    let mut sorted = vec![CellPair::zeroed(); pairs.len()];
    for p in pairs {
        let slot = &mut cursors[p.key as usize];
        sorted[*slot as usize] = *p;
        *slot += 1;
    }
    (sorted, ranges)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    const DIMS: GridDims = GridDims {
        tiles_x: 3,
        tiles_y: 2,
        slices: 4,
    };

    #[test]
    fn key_layout_is_tile_major_with_contiguous_slices() {
        assert_eq!(DIMS.cell_key(0, 0, 0), 0);
        assert_eq!(DIMS.cell_key(0, 0, 3), 3);
        assert_eq!(DIMS.cell_key(1, 0, 0), 4);
        assert_eq!(DIMS.cell_key(0, 1, 0), 12);
        assert_eq!(DIMS.cell_key(2, 1, 3), DIMS.cell_count() - 1);
    }

    #[test]
    fn stages_build_ranges_of_a_small_grid() {
        let spans = [
            Some(CellSpan {
                tile_x: [1, 2],
                tile_y: [0, 0],
                slice: [2, 3],
            }),
            None,
            Some(CellSpan {
                tile_x: [1, 1],
                tile_y: [0, 1],
                slice: [3, 3],
            }),
        ];
        let counts = count_pairs(&spans);
        // One pair per tile, in the span's first slice.
        assert_eq!(counts, [2, 0, 2]);
        let (offsets, total) = exclusive_scan(&counts).unwrap();
        assert_eq!((offsets.as_slice(), total), ([0, 2, 2].as_slice(), 4));
        let pairs = emit_pairs(&spans, &offsets, total, DIMS);
        let keys: Vec<u32> = pairs.iter().map(|p| p.key).collect();
        assert_eq!(keys, [6, 10, 7, 19]);
        let (pairs, ranges) = sort_pairs_by_cell(&pairs, DIMS.cell_count());
        let sorted: Vec<(u32, u32)> = pairs.iter().map(|p| (p.key, p.triangle)).collect();
        assert_eq!(sorted, [(6, 0), (7, 2), (10, 0), (19, 2)]);
        assert_eq!(ranges[7], CellRange { start: 1, end: 2 });
        assert_eq!(ranges[19], CellRange { start: 3, end: 4 });
        assert_eq!(ranges[0], CellRange { start: 0, end: 0 });
        // An empty cell's range is empty, at the next pair's slot.
        assert_eq!(ranges[8], CellRange { start: 2, end: 2 });
        assert_eq!(ranges[23], CellRange { start: 4, end: 4 });
        let non_empty = ranges.iter().filter(|r| r.end > r.start).count();
        assert_eq!(non_empty, 4);
    }

    #[test]
    fn counting_sort_is_a_stable_sort_whose_ranges_cover_every_pair() {
        let mut rng = StdRng::seed_from_u64(3);
        for (cell_count, len) in [(1u32, 3000), (2, 3000), (257, 3000), (70_000, 3000), (9, 0)] {
            let pairs: Vec<CellPair> = (0..len)
                .map(|i| CellPair {
                    key: rng.random_range(0..cell_count),
                    triangle: i,
                })
                .collect();
            let mut expected = pairs.clone();
            expected.sort_by_key(|p| p.key);
            let (sorted, ranges) = sort_pairs_by_cell(&pairs, cell_count);
            assert_eq!(sorted, expected, "cell_count {cell_count}");
            assert_eq!(ranges.len(), cell_count as usize);
            let mut next = 0;
            for (key, r) in (0u32..).zip(&ranges) {
                assert_eq!(r.start, next, "cell_count {cell_count}: cell {key} starts");
                assert!(sorted[r.start as usize..r.end as usize]
                    .iter()
                    .all(|p| p.key == key));
                next = r.end;
            }
            assert_eq!(next, len, "cell_count {cell_count}: ranges cover the pairs");
        }
    }

    #[test]
    fn scan_overflow_is_an_error() {
        assert_eq!(
            exclusive_scan(&[u32::MAX, 1]),
            Err(CameraGridError::TooManyPairs {
                pairs: u32::MAX as u64 + 1
            })
        );
        assert_eq!(exclusive_scan(&[]).unwrap(), (vec![], 0));
    }
}
