//! [`LightIndex`]: a world-space index of light bounds for frustum culling, so
//! that finding the lights a view can see costs time in proportion to what is
//! near the view, not to every light in the world.
//!
//! # A loose, hierarchical hash grid
//! Level `k` is a grid of cubic cells `BASE_CELL · 2^k` wide, stored sparsely
//! (a hash map from cell coordinates to the ids in it). A bound of radius `r`
//! goes to the finest level whose cell is at least `2r` wide, into the cell that
//! holds its centre, so every bound lies inside its cell grown by half a cell
//! on each side (the "loose" cell). Bounds too large for the coarsest level, or
//! not finite, go to one list that every query visits.
//!
//! A query walks, level by level, the cells that can hold the centre of a
//! bound the view keeps (a world-space box around the view volume grown by the
//! level's largest radius; when that box covers more cells than the level
//! holds, the occupied cells themselves) and asks a caller-given test whether
//! each loose cell's bounding sphere touches the view; the ids of every cell
//! that passes come out, in no particular order. The test is conservative
//! (a superset of the lights the exact per-light test keeps), so the caller
//! runs the exact test on the ids and gets the same set as a linear scan.
//!
//! Moving a bound updates its entry in place: nothing moves unless it crosses
//! into another cell or level (a swap-remove there and a push here).
//!
//! A level whose used cells fill a compact box (at most `DENSE_RATIO` box
//! cells per occupied cell, grown by an eighth on each side) also keeps a
//! dense table over that box from cell to id list, and a query reads the
//! table row by row instead of hashing each cell: on `peer-bevy --levels`
//! scene 5 (100,000 lights over 1 km², about 360 cells a frame) the
//! coarse query went from 49–52 to 19–20 µs. A level that has held a cell
//! far out stays on the hash map until it empties (its box only grows).
//!
//! Why not a BVH: with many static lights and a few moving ones, a grid's
//! update is O(1) per moved light and needs no refit or rebalancing, and its
//! query over a bounded view depth is a few hundred cell lookups.

use glam::Vec3;
use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Width of a level-0 cell in world units.
pub const BASE_CELL: f32 = 8.0;
/// Number of grid levels; level `LEVELS − 1` has cells `BASE_CELL · 2^(LEVELS − 1)` wide.
pub const LEVELS: usize = 20;
/// A level whose cell cube holds this many times more cells than are occupied is walked by its occupied cells.
const WALK_OCCUPIED_RATIO: u64 = 1;
/// `level` of an entry in the list of bounds too large (or not finite) for any level.
const HUGE: u8 = u8::MAX;
/// `level` of an id that is not in the index.
const ABSENT: u8 = u8::MAX - 1;
/// Cell coordinates must stay below this in magnitude to fit a key's 21-bit field.
const KEY_LIMIT: i32 = 1 << 20;

/// A fast hasher for cell coordinates (a multiply-xorshift; keys are not adversarial).
#[derive(Default, Clone, Copy)]
pub struct CellHasher(u64);

impl Hasher for CellHasher {
    fn finish(&self) -> u64 {
        let h = self.0.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^ (h >> 29)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01B3);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0 ^ v).wrapping_mul(0xFF51_AFD7_ED55_8CCD);
    }
}

/// Cell key → the place of the cell's id list in [`Level::lists`].
type Cells = HashMap<u64, u32, BuildHasherDefault<CellHasher>>;

/// A [`Dense`] entry for an empty cell.
const EMPTY: u32 = u32::MAX;

/// A level's table of its cells' list places over a box of cells (`EMPTY`
/// where a cell holds nothing), kept while the box is at most
/// [`DENSE_RATIO`] times the occupied cells: a query reads a row of the
/// table in order instead of hashing each cell of the row.
#[derive(Debug, Clone)]
struct Dense {
    lo: [i32; 3],
    dims: [usize; 3],
    at: Vec<u32>,
}

impl Dense {
    /// The entry of cell `c`, if the box holds it.
    fn slot(&self, c: [i32; 3]) -> Option<usize> {
        let d = [0, 1, 2].map(|a| usize::try_from(c[a] - self.lo[a]).ok().filter(|&v| v < self.dims[a]));
        Some((d[2]? * self.dims[1] + d[1]?) * self.dims[0] + d[0]?)
    }
}

/// A level keeps its [`Dense`] table while the table's box holds at most
/// this many cells per occupied cell (or [`DENSE_MIN`] cells in all).
const DENSE_RATIO: usize = 8;
/// See [`DENSE_RATIO`].
const DENSE_MIN: usize = 4096;

/// Where an id sits: its level, its cell's key and its position in that cell.
#[derive(Clone, Copy, Debug)]
struct Loc {
    level: u8,
    key: u64,
    at: u32,
}

const NOWHERE: Loc = Loc {
    level: ABSENT,
    key: 0,
    at: 0,
};

#[derive(Default, Debug, Clone)]
struct Level {
    cells: Cells,
    /// The occupied cells' id lists; an emptied one waits in `free`.
    lists: Vec<Vec<u32>>,
    free: Vec<u32>,
    /// Inclusive bounds of the cell coordinates ever used (grown on insert, reset on clear).
    lo: [i32; 3],
    hi: [i32; 3],
    dense: Option<Dense>,
    /// Without a table: the occupied cell count at which one is tried again.
    dense_retry: usize,
}

impl Level {
    /// The place in `lists` of cell `key`'s list (coordinates `c`), made if
    /// the cell was empty (and entered in the table, or the table rebuilt;
    /// `bulk`: dropped instead, for [`LightIndex::end_bulk`] to build once).
    fn list_for(&mut self, key: u64, c: [i32; 3], bulk: bool) -> u32 {
        match self.cells.get(&key) {
            Some(&i) => i,
            None => {
                let i = self.free.pop().unwrap_or_else(|| {
                    self.lists.push(Vec::new());
                    (self.lists.len() - 1) as u32
                });
                self.cells.insert(key, i);
                match self.dense.as_ref().and_then(|d| d.slot(c)) {
                    _ if bulk => self.dense = None,
                    Some(at) => self.dense.as_mut().expect("a table").at[at] = i,
                    None => self.rebuild_dense(),
                }
                i
            }
        }
    }

    /// A new table over the used box grown by an eighth of its extent on
    /// each side (at least two cells), if that box is small enough; else none
    /// until the occupied cells have doubled.
    fn rebuild_dense(&mut self) {
        self.dense = None;
        if self.cells.is_empty() || self.cells.len() < self.dense_retry {
            return;
        }
        let pad = [0, 1, 2].map(|a| ((self.hi[a] - self.lo[a]) / 8).max(2));
        let lo = [0, 1, 2].map(|a| self.lo[a].saturating_sub(pad[a]));
        let dims = [0, 1, 2].map(|a| (i64::from(self.hi[a]) + i64::from(pad[a]) - i64::from(lo[a]) + 1) as u64);
        let volume = dims.iter().try_fold(1u64, |v, &d| v.checked_mul(d));
        let limit = (DENSE_RATIO * self.cells.len()).max(DENSE_MIN) as u64;
        let Some(volume) = volume.filter(|&v| v <= limit) else {
            self.dense_retry = 2 * self.cells.len().max(1);
            return;
        };
        let mut dense = Dense {
            lo,
            dims: dims.map(|d| d as usize),
            at: vec![EMPTY; volume as usize],
        };
        for (&key, &i) in &self.cells {
            let at = dense.slot(coords_of(key)).expect("a used cell inside the box");
            dense.at[at] = i;
        }
        self.dense = Some(dense);
    }
}

/// The index of light bounds; ids are small integers chosen by the caller
/// (stable slot numbers), each in the index at most once.
#[derive(Debug, Clone)]
pub struct LightIndex {
    levels: Vec<Level>,
    huge: Vec<u32>,
    locs: Vec<Loc>,
    /// Between [`Self::begin_bulk`] and [`Self::end_bulk`].
    bulk: bool,
    /// During a bulk insert: the level, key and list of the cell the last
    /// id went to, for the next id of the same cell (a build inserts its
    /// records in cell order) to skip the hash lookup.
    last_cell: Option<(u8, u64, u32)>,
}

impl Default for LightIndex {
    fn default() -> Self {
        Self {
            levels: vec![Level::default(); LEVELS],
            huge: Vec::new(),
            locs: Vec::new(),
            bulk: false,
            last_cell: None,
        }
    }
}

fn pack(c: [i32; 3]) -> u64 {
    // 21 bits per axis: cells within ±2^20 of the origin (4 000 km at level 0; see `KEY_LIMIT`).
    let m = |v: i32| (v as u64) & 0x1F_FFFF;
    m(c[0]) | (m(c[1]) << 21) | (m(c[2]) << 42)
}

fn cell_size(level: usize) -> f32 {
    BASE_CELL * (1u32 << level) as f32
}

fn coords(p: Vec3, size: f32) -> [i32; 3] {
    // Floor by truncation and a correction: `f32::floor` is a libm call on baseline x86-64.
    let floor = |v: f32| {
        let t = v as i32;
        t - i32::from(v < t as f32)
    };
    // Clamped first: far outside the key range (then too far for any level), and no i32 overflow.
    let limit = Vec3::splat(2.0 * KEY_LIMIT as f32);
    // `size` is a power of two, so its reciprocal is exact and the product is the quotient.
    let c = (p * size.recip()).clamp(-limit, limit);
    [floor(c.x), floor(c.y), floor(c.z)]
}

// `level_for` reads the level off the radius's exponent, for cells of `8 · 2^k`.
const _: () = assert!(BASE_CELL == 8.0);

/// The level for a bound of `radius`: the finest whose cells are at least
/// `2 · radius` wide (`radius ≤ 4 · 2^k`), read off the float's exponent.
fn level_for(center: Vec3, radius: f32) -> Option<usize> {
    if !(center.is_finite() && radius.is_finite()) {
        return None;
    }
    if radius <= 0.5 * BASE_CELL {
        return Some(0);
    }
    // A finite radius above 4 is a normal float `m · 2^e`, 1 ≤ m < 2: the
    // smallest `j` with `radius ≤ 2^j` is `e`, or `e + 1` past a power of two.
    let bits = radius.to_bits();
    let e = ((bits >> 23) & 0xff) as usize - 127;
    let j = e + usize::from(bits & 0x7f_ffff != 0);
    Some(j - 2).filter(|&k| k < LEVELS)
}

impl LightIndex {
    /// Number of ids in the index.
    pub fn len(&self) -> usize {
        self.huge.len()
            + self
                .levels
                .iter()
                .map(|l| l.lists.iter().map(Vec::len).sum::<usize>())
                .sum::<usize>()
    }

    /// Whether the index holds no id.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Makes room for ids below `ids` and about `cells` occupied level-0 cells.
    pub fn reserve(&mut self, ids: usize, cells: usize) {
        self.locs.reserve(ids.saturating_sub(self.locs.len()));
        let level0 = &mut self.levels[0].cells;
        level0.reserve(cells.saturating_sub(level0.len()));
    }

    /// Starts many inserts in a row (a whole store's): the levels' dense
    /// tables are left out until [`Self::end_bulk`] builds each once,
    /// instead of being grown again and again as the inserts spread.
    pub fn begin_bulk(&mut self) {
        self.bulk = true;
        self.last_cell = None;
    }

    /// Ends [`Self::begin_bulk`]: each level's table built, where compact enough.
    pub fn end_bulk(&mut self) {
        self.bulk = false;
        self.last_cell = None;
        for l in &mut self.levels {
            l.dense_retry = 0;
            l.rebuild_dense();
        }
    }

    /// Forgets every id.
    pub fn clear(&mut self) {
        for l in &mut self.levels {
            *l = Level::default();
        }
        self.huge.clear();
        self.locs.clear();
        self.bulk = false;
        self.last_cell = None;
    }

    /// Where a bound goes: its level, its cell's key and coordinates (the
    /// list of bounds too large or too far for the grid: `HUGE`).
    fn place_of(center: Vec3, radius: f32) -> (u8, u64, [i32; 3]) {
        // Cells beyond the 21-bit key range (thousands of km out) go to the list every query visits.
        match level_for(center, radius).map(|k| (k, coords(center, cell_size(k)))) {
            Some((k, c)) if c.iter().all(|v| v.abs() < KEY_LIMIT) => (k as u8, pack(c), c),
            _ => (HUGE, 0, [0; 3]),
        }
    }

    /// The order in which a query visits the cell a bound (`center`,
    /// `radius`) goes to: level by level, and within a level by cell `z`,
    /// then `y`, then `x` (the bounds too large for the grid last). Ids
    /// numbered in this order put the bounds of one cell, and of cells side
    /// by side along `x`, next to each other.
    pub fn visit_order(center: Vec3, radius: f32) -> u64 {
        let (level, _, c) = Self::place_of(center, radius);
        // 5 bits of level (`LEVELS` ≤ 31, `HUGE` clamped to 31), 3 × 19 bits of
        // coordinates offset to be non-negative (cells within ±2^18 of the
        // origin, 2,000 km at level 0, keep their order; farther ones clamp).
        let biased = |v: i32| (i64::from(v) + (1 << 18)).clamp(0, (1 << 19) - 1) as u64;
        (u64::from(level.min(31)) << 57) | (biased(c[2]) << 38) | (biased(c[1]) << 19) | biased(c[0])
    }

    /// `id`'s entry (where it sits), for a caller to prefetch before a
    /// [`Self::set`] of it (`None` past the end).
    #[inline(always)]
    pub(crate) fn entry(&self, id: u32) -> Option<&impl Sized> {
        self.locs.get(id as usize)
    }

    /// Puts `id` with the bound (`center`, `radius`) in the index, or moves it there.
    pub fn set(&mut self, id: u32, center: Vec3, radius: f32) {
        let i = id as usize;
        if self.locs.len() <= i {
            self.locs.resize(i + 1, NOWHERE);
        }
        let (level, key, c) = Self::place_of(center, radius);
        let old = self.locs[i];
        if old.level == level && old.key == key {
            return;
        }
        self.remove(id);
        let at = if level == HUGE {
            self.huge.push(id);
            self.huge.len() - 1
        } else {
            let l = &mut self.levels[level as usize];
            if l.cells.is_empty() {
                // An emptied level starts afresh: its box, and its table.
                (l.lo, l.hi) = (c, c);
                (l.dense, l.dense_retry) = (None, 0);
            }
            l.lo = [0, 1, 2].map(|a| l.lo[a].min(c[a]));
            l.hi = [0, 1, 2].map(|a| l.hi[a].max(c[a]));
            let i = match self.last_cell {
                Some((lv, k, i)) if (lv, k) == (level, key) => i,
                _ => {
                    let i = l.list_for(key, c, self.bulk);
                    self.last_cell = self.bulk.then_some((level, key, i));
                    i
                }
            };
            let cell = &mut l.lists[i as usize];
            cell.push(id);
            cell.len() - 1
        };
        self.locs[i] = Loc {
            level,
            key,
            at: at as u32,
        };
    }

    /// Takes `id` out of the index (nothing if it is not in it).
    pub fn remove(&mut self, id: u32) {
        let Some(&loc) = self.locs.get(id as usize) else { return };
        if loc.level != ABSENT {
            // Its cell may empty and its list go to another cell.
            self.last_cell = None;
        }
        let (list, cell) = match loc.level {
            ABSENT => return,
            HUGE => (&mut self.huge, None),
            k => {
                let l = &mut self.levels[k as usize];
                let i = *l.cells.get(&loc.key).expect("an indexed cell");
                (&mut l.lists[i as usize], Some(i))
            }
        };
        list.swap_remove(loc.at as usize);
        if let Some(&moved) = list.get(loc.at as usize) {
            self.locs[moved as usize].at = loc.at;
        }
        if let Some(i) = cell.filter(|_| list.is_empty()) {
            let l = &mut self.levels[loc.level as usize];
            l.cells.remove(&loc.key);
            l.free.push(i);
            if let Some(d) = &mut l.dense
                && let Some(at) = d.slot(coords_of(loc.key))
            {
                d.at[at] = EMPTY;
            }
        }
        self.locs[id as usize] = NOWHERE;
    }

    /// Appends to `out` the ids of every loose cell whose centre cell overlaps
    /// `region(r)` and for which `touches(centre, radius)` holds of the loose
    /// cell's bounding sphere, then every id too large for the grid.
    /// `region(r)` must be a box holding every centre of a bound of radius `r`
    /// that the caller's exact test could keep, and `touches` must be
    /// conservative, for the caller's exact test to see every light it would keep.
    pub fn query(
        &self,
        region: impl Fn(f32) -> (Vec3, Vec3),
        mut touches: impl FnMut(Vec3, f32) -> bool,
        out: &mut Vec<u32>,
    ) {
        for (k, level) in self.levels.iter().enumerate() {
            if level.cells.is_empty() {
                continue;
            }
            let size = cell_size(k);
            // The loose cell's sphere: the cube's half-diagonal plus the largest radius it holds (half a cell).
            let radius = size * (0.5 * 3f32.sqrt() + 0.5);
            let (lo, hi) = region(size * 0.5);
            let (a, b) = (coords(lo, size), coords(hi, size));
            let (a, b) = (
                [0, 1, 2].map(|i| a[i].max(level.lo[i])),
                [0, 1, 2].map(|i| b[i].min(level.hi[i])),
            );
            if (0..3).any(|i| a[i] > b[i]) {
                continue;
            }
            let span: u64 = (0..3).map(|i| (b[i] - a[i]) as u64 + 1).product();
            let centre = |c: [i32; 3]| (Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) + 0.5) * size;
            if let Some(d) = &level.dense {
                // Row by row through the table (the used box lies inside it).
                let width = (b[0] - a[0]) as usize + 1;
                for z in a[2]..=b[2] {
                    for y in a[1]..=b[1] {
                        let first = d.slot([a[0], y, z]).expect("the used box inside the table");
                        for (x, &i) in (a[0]..).zip(&d.at[first..first + width]) {
                            if i != EMPTY && touches(centre([x, y, z]), radius) {
                                out.extend_from_slice(&level.lists[i as usize]);
                            }
                        }
                    }
                }
                continue;
            }
            if span > level.cells.len() as u64 * WALK_OCCUPIED_RATIO {
                for (&key, &i) in &level.cells {
                    let c = coords_of(key);
                    if (0..3).all(|i| a[i] <= c[i] && c[i] <= b[i]) && touches(centre(c), radius) {
                        out.extend_from_slice(&level.lists[i as usize]);
                    }
                }
                continue;
            }
            for z in a[2]..=b[2] {
                for y in a[1]..=b[1] {
                    for x in a[0]..=b[0] {
                        let c = [x, y, z];
                        if let Some(&i) = level.cells.get(&pack(c))
                            && touches(centre(c), radius)
                        {
                            out.extend_from_slice(&level.lists[i as usize]);
                        }
                    }
                }
            }
        }
        out.extend_from_slice(&self.huge);
    }

    /// Heap bytes held (capacity, not length), for memory reports.
    pub fn heap_bytes(&self) -> usize {
        let per_cell = size_of::<u64>() + size_of::<u32>() + 1;
        self.locs.capacity() * size_of::<Loc>()
            + self.huge.capacity() * 4
            + self
                .levels
                .iter()
                .map(|l| {
                    l.cells.capacity() * per_cell
                        + l.lists.capacity() * size_of::<Vec<u32>>()
                        + l.lists.iter().map(|v| v.capacity() * 4).sum::<usize>()
                        + l.free.capacity() * 4
                        + l.dense.as_ref().map_or(0, |d| d.at.capacity() * 4)
                })
                .sum::<usize>()
    }
}

/// Unpacks a cell key (sign-extending each 21-bit field).
fn coords_of(key: u64) -> [i32; 3] {
    let f = |s: u32| (((key >> s) & 0x1F_FFFF) as i32) << 11 >> 11;
    [f(0), f(21), f(42)]
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rng(u64);
    impl Rng {
        fn f(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// A query's ids are exactly those of the loose cells its region and
    /// test take in, through inserts, moves and removals: on a compact level
    /// whose dense table is built and grown as lights spread (steps below
    /// 10,000), then the same level with lights far out, too sparse for a
    /// table, then emptied, and compact again (with a table) from 28,000.
    #[test]
    fn queries_return_exactly_the_cells_they_take_in() {
        let mut rng = Rng(11);
        let mut index = LightIndex::default();
        let n = 3000;
        let mut bounds: Vec<Option<(Vec3, f32)>> = vec![None; n];
        let mut seen = [[0; 2]; 4];
        for step in 0..34_000 {
            let phase = [10_000, 20_000, 28_000].iter().filter(|&&end| step >= end).count();
            let id = (rng.f() * n as f32) as usize % n;
            let roll = rng.f();
            if roll < 0.15 || phase == 2 {
                if phase == 2 {
                    // Every light out, a few at a time.
                    (0..n).filter(|i| i % 8000 == step % 8000).for_each(|i| {
                        index.remove(i as u32);
                        bounds[i] = None;
                    });
                }
                index.remove(id as u32);
                bounds[id] = None;
            } else {
                // A compact patch of small lights, growing; in phase 1 now and then one far out or large.
                let spread = if phase != 1 || roll < 0.97 {
                    40.0 + step as f32 % 10_000.0 * 0.01
                } else {
                    3000.0
                };
                let c = Vec3::new(rng.f() - 0.5, rng.f() * 0.01, rng.f() - 0.5) * spread;
                let r = if roll > 0.99 { 30.0 } else { 0.3 + rng.f() * 2.7 };
                index.set(id as u32, c, r);
                bounds[id] = Some((c, r));
            }
            if step % 300 != 0 {
                continue;
            }
            if !index.levels[0].cells.is_empty() {
                seen[phase][usize::from(index.levels[0].dense.is_some())] += 1;
            }
            let q = (Vec3::new(rng.f(), 0.0, rng.f()) - 0.5) * 150.0;
            let qr = rng.f() * 40.0;
            let region = |r: f32| (q - qr - r, q + qr + r);
            let touches = |c: Vec3, r: f32| c.distance(q) <= r + qr;
            let mut got = Vec::new();
            index.query(region, touches, &mut got);
            let mut expected: Vec<u32> = (0u32..)
                .zip(&bounds)
                .filter_map(|(i, b)| Some((i, (*b)?)))
                .filter(|&(_, (c, r))| match level_for(c, r) {
                    None => true,
                    Some(k) => {
                        let size = cell_size(k);
                        let cell = coords(c, size);
                        let (lo, hi) = region(size * 0.5);
                        let (a, b) = (coords(lo, size), coords(hi, size));
                        let centre = (Vec3::new(cell[0] as f32, cell[1] as f32, cell[2] as f32) + 0.5) * size;
                        (0..3).all(|i| a[i] <= cell[i] && cell[i] <= b[i])
                            && touches(centre, size * (0.5 * 3f32.sqrt() + 0.5))
                    }
                })
                .map(|(i, _)| i)
                .collect();
            got.sort_unstable();
            expected.sort_unstable();
            assert_eq!(got, expected, "step {step}");
            assert_eq!(index.len(), bounds.iter().flatten().count());
        }
        // [sparse, dense] per phase.
        assert!(
            seen[0][0] == 0 && seen[0][1] > 20,
            "compact: a table throughout: {seen:?}"
        );
        assert!(seen[1][0] > 20, "far lights: no table: {seen:?}");
        assert!(seen[3][1] > 10 && seen[3][0] == 0, "compact again: a table: {seen:?}");
    }

    #[test]
    fn the_level_is_the_finest_whose_cells_hold_the_bound() {
        let by_search = |r: f32| (0..LEVELS).find(|&k| 2.0 * r <= cell_size(k));
        let mut radii = vec![0.0, -1.0, 1e-30, 0.3, 3.999_999, 4.0, 4.000_001, 1e9, f32::MAX];
        for k in 0..LEVELS as i32 + 3 {
            let edge = 4.0 * 2f32.powi(k);
            radii.extend([
                edge,
                f32::from_bits(edge.to_bits() - 1),
                f32::from_bits(edge.to_bits() + 1),
                edge * 1.5,
            ]);
        }
        let mut rnd = Rng(7);
        radii.extend((0..100_000).map(|_| 2f32.powf(rnd.f() * 30.0 - 5.0)));
        for r in radii {
            assert_eq!(level_for(Vec3::ZERO, r), by_search(r), "radius {r:e}");
        }
        assert_eq!(level_for(Vec3::ZERO, f32::INFINITY), None);
        assert_eq!(level_for(Vec3::ZERO, f32::NAN), None);
        assert_eq!(level_for(Vec3::NAN, 1.0), None);
    }

    #[test]
    fn keys_round_trip() {
        for c in [[0, 0, 0], [-1, 5, -7], [1 << 19, -(1 << 19), 3]] {
            assert_eq!(coords_of(pack(c)), c);
        }
    }

    /// Inserts, moves and removals between `begin_bulk` and `end_bulk`
    /// (where an insert next to the last one into the same cell skips the
    /// hash lookup) leave the index as they leave it one by one: the same
    /// ids in every cell, also when a cell empties (its id moved to another
    /// cell, to the list of bounds too large for the grid, or removed) and
    /// then takes an id again.
    #[test]
    fn bulk_inserts_leave_what_single_inserts_leave() {
        let mut rnd = Rng(11);
        let (mut bulk, mut single) = (LightIndex::default(), LightIndex::default());
        bulk.begin_bulk();
        let cell = |i: u32| Vec3::new((i % 4) as f32 * 8.0 + 1.0, 1.0, (i / 4 % 3) as f32 * 8.0 + 1.0);
        for step in 0..20_000u32 {
            let id = (rnd.f() * 300.0) as u32;
            let r = match step % 97 {
                0 => f32::INFINITY,
                1 => 1e9,
                _ => 0.5 + rnd.f() * 3.0,
            };
            let p = cell((rnd.f() * 12.0) as u32);
            for index in [&mut bulk, &mut single] {
                if step % 13 == 5 {
                    index.remove(id);
                } else {
                    index.set(id, p, r);
                }
            }
        }
        // The sequence the cached cell must not survive: a cell emptied by a
        // move to the huge list, then given an id again.
        for index in [&mut bulk, &mut single] {
            for id in 0..300 {
                index.remove(id);
            }
            index.set(1, cell(0), 1.0);
            index.set(1, cell(0), 1e9);
            index.set(2, cell(0), 1.0);
            index.set(3, cell(5), 1.0);
            index.remove(3);
            index.set(4, cell(5), 1.0);
        }
        bulk.end_bulk();
        for i in 0..12 {
            let p = cell(i);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            bulk.query(|_| (p - 0.1, p + 0.1), |_, _| true, &mut a);
            single.query(|_| (p - 0.1, p + 0.1), |_, _| true, &mut b);
            a.sort_unstable();
            b.sort_unstable();
            assert_eq!(a, b, "cell {i}");
        }
        let mut all = Vec::new();
        bulk.query(|_| (Vec3::splat(-1e3), Vec3::splat(1e3)), |_, _| true, &mut all);
        all.sort_unstable();
        assert_eq!(all, [1, 2, 4]);
        assert_eq!(bulk.len(), 3);
    }

    /// A query with a sphere test returns a superset of the bounds that touch the sphere,
    /// through inserts, moves and removals.
    #[test]
    fn queries_find_every_touching_bound() {
        let mut rng = Rng(3);
        let mut index = LightIndex::default();
        let mut bounds: Vec<Option<(Vec3, f32)>> = vec![None; 2000];
        for step in 0..20_000 {
            let id = (rng.f() * 2000.0) as usize;
            if rng.f() < 0.2 {
                index.remove(id as u32);
                bounds[id] = None;
            } else {
                let c = (Vec3::new(rng.f(), rng.f(), rng.f()) - 0.5) * 400.0;
                let r = if rng.f() < 0.01 {
                    f32::INFINITY
                } else {
                    rng.f().powi(3) * 60.0
                };
                index.set(id as u32, c, r);
                bounds[id] = Some((c, r));
            }
            if step % 500 == 0 {
                let q = (Vec3::new(rng.f(), rng.f(), rng.f()) - 0.5) * 400.0;
                let qr = rng.f() * 50.0;
                let touches = |c: Vec3, r: f32| c.distance(q) <= r + qr;
                let mut out = Vec::new();
                index.query(|r| (q - qr - r, q + qr + r), touches, &mut out);
                let mut sorted = out.clone();
                sorted.sort();
                sorted.dedup();
                assert_eq!(sorted.len(), out.len(), "no id twice");
                for (i, b) in bounds.iter().enumerate() {
                    if let Some((c, r)) = *b
                        && c.distance(q) <= r + qr
                    {
                        assert!(out.contains(&(i as u32)), "step {step}: bound {i} missed");
                    }
                }
                let live = bounds.iter().flatten().count();
                assert_eq!(index.len(), live);
            }
        }
    }
}
