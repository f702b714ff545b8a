//! Levels from a seed.
//!
//! The layout is a walk from the start towards −Z: *torch stretches* that
//! wander (forward steps and short sideways runs, never doubling back, so the
//! path never touches itself) and, between them, straight *spot stretches*
//! that only a moving spot light reveals. The tile before each spot stretch
//! is a shrine. Torches go beside the path every few tiles, then more are
//! added wherever a path tile would be too dim at the low point of its
//! flicker, and none may spill onto a spot stretch. The result must pass
//! [`verify::check`]; a layout that does not is thrown away and the next
//! one is drawn from the same seed (see [`SplitMix64::fork`]).
//!
//! Difficulty raises the number and length of the spot stretches, spaces the
//! torches further, dims them, and shortens the lantern's fuel and the grace
//! in the dark ([`Params::for_difficulty`]).

use super::*;
use crate::rng::{SplitMix64, mix};

const WIDTH: i32 = 9;
const ATTEMPTS: u32 = 64;
/// Height of a torch's flame; how far it stands out from the tile centre.
const TORCH_HEIGHT: f32 = 1.3;
const TORCH_OFFSET: f32 = 0.55;
const TORCH_RANGE: f32 = 3.0;
const TORCH_COLOR: Vec3 = Vec3::new(1.0, 0.55, 0.2);
const POST_HEIGHT: f32 = 0.7;
const POST_OFFSET: f32 = 0.5;
const POST_RANGE: f32 = 1.25;
const POST_COLOR: Vec3 = Vec3::new(0.7, 0.42, 0.17);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SpotKind {
    Lighthouse,
    Guard,
    Chain,
}

/// The layout knobs for one difficulty.
struct Plan {
    torch_len: (i32, i32),
    spot_len: (i32, i32),
    spots: usize,
    spacing: usize,
    torch_intensity: f32,
    lateral: f32,
}

impl Plan {
    fn for_difficulty(d: u32) -> Self {
        match d {
            1 => Self {
                torch_len: (5, 7),
                spot_len: (3, 3),
                spots: 3,
                spacing: 2,
                torch_intensity: 2.2,
                lateral: 0.35,
            },
            2 => Self {
                torch_len: (4, 6),
                spot_len: (3, 4),
                spots: 4,
                spacing: 3,
                torch_intensity: 2.0,
                lateral: 0.4,
            },
            _ => Self {
                torch_len: (4, 5),
                spot_len: (4, 5),
                spots: 5,
                spacing: 3,
                torch_intensity: 1.8,
                lateral: 0.45,
            },
        }
    }
}

/// Generates the level for `seed` at `difficulty` (1 to 3, clamped).
pub fn generate(seed: u64, difficulty: u32) -> Result<Level, LevelError> {
    let params = Params::for_difficulty(difficulty);
    let mut last = String::new();
    for attempt in 0..ATTEMPTS {
        let rng = SplitMix64::new(seed).fork(attempt as u64);
        let level = layout(rng, seed, params).and_then(|l| verify::check(&l).map(|()| l));
        match level {
            Ok(level) => return Ok(level),
            Err(e) => last = e,
        }
    }
    Err(LevelError::Unplayable {
        seed,
        difficulty: params.difficulty,
        attempts: ATTEMPTS,
        last,
    })
}

/// The path walker.
struct Walk {
    path: Vec<IVec2>,
    cursor: IVec2,
    since_lateral: u32,
}

impl Walk {
    fn forward(&mut self) {
        self.cursor.y += 1;
        self.path.push(self.cursor);
        self.since_lateral += 1;
    }

    /// A sideways run of one or two tiles, staying off the outer columns.
    fn lateral(&mut self, rng: &mut SplitMix64) -> usize {
        let len = rng.range_i32(1, 2);
        let dir = if rng.chance(0.5) { 1 } else { -1 };
        let dir = if (1..WIDTH - 1).contains(&(self.cursor.x + dir * len)) {
            dir
        } else {
            -dir
        };
        let mut n = 0;
        for _ in 0..len {
            let next = self.cursor.x + dir;
            if !(1..WIDTH - 1).contains(&next) {
                break;
            }
            self.cursor.x = next;
            self.path.push(self.cursor);
            n += 1;
        }
        self.since_lateral = 0;
        n
    }

    fn torch_stretch(&mut self, rng: &mut SplitMix64, len: i32, lateral: f32) {
        let mut added = 0;
        while added < len {
            if self.since_lateral >= 2 && rng.chance(lateral) {
                let n = self.lateral(rng);
                if n > 0 {
                    added += n as i32;
                    continue;
                }
            }
            self.forward();
            added += 1;
        }
    }
}

fn layout(mut rng: SplitMix64, seed: u64, params: Params) -> Result<Level, String> {
    let plan = Plan::for_difficulty(params.difficulty);
    let start = IVec2::new(WIDTH / 2, 1);
    let mut walk = Walk {
        path: vec![start],
        cursor: start,
        since_lateral: 0,
    };
    let mut kinds = vec![SpotKind::Lighthouse, SpotKind::Guard, SpotKind::Chain];
    while kinds.len() < plan.spots {
        kinds.push(kinds[rng.range_i32(0, 2) as usize]);
    }
    let (mut shrines, mut stretches) = (Vec::new(), Vec::new());
    for kind in kinds.iter().copied().take(plan.spots) {
        let len = rng.range_i32(plan.torch_len.0, plan.torch_len.1);
        walk.torch_stretch(&mut rng, len, plan.lateral);
        shrines.push(walk.cursor);
        let first = walk.path.len();
        for _ in 0..rng.range_i32(plan.spot_len.0, plan.spot_len.1) {
            walk.forward();
        }
        stretches.push((kind, walk.path[first..].to_vec()));
        walk.since_lateral = 0;
        walk.forward();
    }
    let len = rng.range_i32(plan.torch_len.0, plan.torch_len.1);
    walk.torch_stretch(&mut rng, len, plan.lateral);
    walk.forward();
    let exit = walk.cursor;
    let mut grid = hazards(seed, exit.y + 3);
    for &t in &walk.path {
        grid.set(t, Tile::Floor);
    }
    for &s in &shrines {
        grid.set(s, Tile::Shrine);
    }
    grid.set(exit, Tile::Exit);
    let mut spots = Vec::new();
    let mut spot_tiles = Vec::new();
    for (kind, tiles) in &stretches {
        spot_tiles.extend(tiles.iter().map(|&t| (t, spots.len())));
        spots.push(spot_for(*kind, tiles, &mut rng));
    }
    let mut level = Level {
        name: format!("seed {seed}, difficulty {}", params.difficulty),
        grid,
        start,
        exit,
        path: walk.path,
        spot_tiles,
        torches: Vec::new(),
        spots,
        params,
    };
    place_lights(&mut level, &plan, &shrines, &mut rng)?;
    Ok(level)
}

/// Hazards everywhere, in 2×2 blocks of one kind.
fn hazards(seed: u64, rows: i32) -> Grid {
    let mut grid = Grid::new(WIDTH, rows, Tile::Hazard(Hazard::Pit));
    for row in 0..rows {
        for col in 0..WIDTH {
            let block = mix(seed ^ mix(((col / 2) as u64) << 32 | (row / 2) as u64));
            let kind = [Hazard::Pit, Hazard::Water, Hazard::Spikes][(block % 3) as usize];
            grid.set(IVec2::new(col, row), Tile::Hazard(kind));
        }
    }
    grid
}

/// The rig for a straight stretch of `tiles` (in walking order).
fn spot_for(kind: SpotKind, tiles: &[IVec2], rng: &mut SplitMix64) -> Spot {
    let first = tile_center(tiles[0]);
    let last = tile_center(tiles[tiles.len() - 1]);
    let mid = (first + last) * 0.5;
    // The rig stands on the side with more room.
    let side = if tiles[0].x <= WIDTH / 2 { 1.0 } else { -1.0 };
    match kind {
        SpotKind::Lighthouse => {
            let period = rng.range_f32(5.0, 7.0);
            Spot::Lighthouse(Lighthouse {
                base: mid + Vec3::X * side * 3.5,
                height: 3.2,
                reach: 3.5,
                // The beam crosses the path moving forward (−Z).
                speed: -side * std::f32::consts::TAU / period,
                phase: rng.range_f32(0.0, std::f32::consts::TAU),
            })
        }
        SpotKind::Guard => {
            let x = Vec3::X * side * 1.6;
            Spot::Guard(Guard {
                from: first + x + Vec3::Z * 0.6,
                to: last + x - Vec3::Z * 0.6,
                speed: rng.range_f32(1.1, 1.5),
                aim: -x,
            })
        }
        SpotKind::Chain => {
            let height = 3.4;
            let half = (tiles.len() as f32 - 1.0) * 0.5 * TILE + 0.35;
            Spot::Chain(Chain {
                anchor: mid + Vec3::Y * height,
                length: 1.6,
                amplitude: (half / height).atan(),
                period: rng.range_f32(3.0, 4.0),
                phase: rng.range_f32(0.0, std::f32::consts::TAU),
            })
        }
    }
}

/// Shrine and exit lights, torches every few tiles, then more where a tile is too dim.
fn place_lights(level: &mut Level, plan: &Plan, shrines: &[IVec2], rng: &mut SplitMix64) -> Result<(), String> {
    let mut key = || rng.next_u64();
    for &s in shrines {
        level.torches.push(Torch {
            kind: TorchKind::Shrine,
            position: tile_center(s) + Vec3::Y * 1.1,
            color: Vec3::new(0.35, 0.6, 1.0) * 1.2,
            range: 1.4,
            key: 0,
        });
    }
    level.torches.push(Torch {
        kind: TorchKind::Exit,
        position: tile_center(level.exit) + Vec3::Y * 1.8,
        color: Vec3::new(0.4, 1.0, 0.55) * 2.0,
        range: 2.6,
        key: 0,
    });
    let lit: Vec<IVec2> = level
        .path
        .iter()
        .copied()
        .filter(|t| !level.spot_tiles.iter().any(|(s, _)| s == t))
        .collect();
    for (i, &t) in lit.iter().enumerate() {
        if i % plan.spacing == 0 {
            let k = key();
            try_torch(level, t, false, plan, k);
        }
    }
    for &t in &lit {
        for post in [false, true] {
            if verify::static_bounds(&level.torches, t).0 >= verify::LIT_MARGIN * SAFE_LEVEL {
                break;
            }
            let k = key();
            try_torch(level, t, post, plan, k);
        }
        if verify::static_bounds(&level.torches, t).0 < verify::LIT_MARGIN * SAFE_LEVEL {
            return Err(format!(
                "no torch can light path tile {t} without spilling onto a spot stretch"
            ));
        }
    }
    Ok(())
}

/// Adds a torch (or a low post) beside tile `t`, standing on the edge of a
/// hazard neighbour, if one fits without spilling onto the spot stretches.
fn try_torch(level: &mut Level, t: IVec2, post: bool, plan: &Plan, key: u64) -> bool {
    let progress = level.progress(tile_center(t));
    let torch_color = TORCH_COLOR * plan.torch_intensity * (1.0 - 0.3 * progress);
    let (height, offset, range, color, kind) = if post {
        (POST_HEIGHT, POST_OFFSET, POST_RANGE, POST_COLOR, TorchKind::Post)
    } else {
        (TORCH_HEIGHT, TORCH_OFFSET, TORCH_RANGE, torch_color, TorchKind::Torch)
    };
    // Sides in an order fixed by the key, so torches do not all stand on one side.
    let mut sides = [DIRECTIONS[3], DIRECTIONS[2], DIRECTIONS[0], DIRECTIONS[1]];
    sides.rotate_left((key % 4) as usize);
    for dir in sides {
        if level.grid.get(t + dir).is_safe() {
            continue;
        }
        let step = Vec3::new(dir.x as f32, 0.0, -(dir.y as f32));
        let torch = Torch {
            kind,
            position: tile_center(t) + step * offset + Vec3::Y * height,
            color,
            range,
            key,
        };
        let spills = level.spot_tiles.iter().any(|&(s, _)| {
            let (_, hi) = verify::static_bounds(&level.torches, s);
            hi + verify::torch_max(&torch, tile_center(s)) > verify::MAX_SPILL
        });
        if !spills {
            level.torches.push(torch);
            return true;
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generation_is_deterministic_and_seeds_differ() {
        let a = generate(5, 2).expect("level");
        let b = generate(5, 2).expect("level");
        let c = generate(6, 2).expect("level");
        assert_eq!(a, b);
        assert_ne!(a.path, c.path);
    }

    #[test]
    fn path_is_a_simple_walk_from_start_to_exit_through_hazards() {
        for seed in 0..40 {
            for d in 1..=3 {
                let l = generate(seed, d).unwrap_or_else(|e| panic!("seed {seed} d {d}: {e}"));
                assert_eq!(l.path.first(), Some(&l.start));
                assert_eq!(l.path.last(), Some(&l.exit));
                for w in l.path.windows(2) {
                    assert_eq!((w[1] - w[0]).abs().element_sum(), 1, "steps are to a neighbour");
                }
                // Only consecutive path tiles touch: no shortcuts.
                for (i, a) in l.path.iter().enumerate() {
                    for (j, b) in l.path.iter().enumerate() {
                        if (*a - *b).abs().element_sum() == 1 {
                            assert_eq!(i.abs_diff(j), 1, "seed {seed}: tiles {a} and {b} touch");
                        }
                    }
                }
                let safe = l.grid.iter().filter(|(_, t)| t.is_safe()).count();
                assert_eq!(safe, l.path.len(), "every tile off the path is a hazard");
                assert!(!l.spot_tiles.is_empty());
                assert!(verify::check(&l).is_ok());
            }
        }
    }

    #[test]
    fn harder_levels_are_longer_with_more_spot_tiles_and_less_fuel() {
        let (mut spot, mut len) = ([0usize; 3], [0usize; 3]);
        for seed in 0..20 {
            for d in 1..=3u32 {
                let l = generate(seed, d).expect("level");
                spot[d as usize - 1] += l.spot_tiles.len();
                len[d as usize - 1] += l.path.len();
            }
        }
        assert!(spot[0] < spot[1] && spot[1] < spot[2], "{spot:?}");
        assert!(len[0] < len[2], "{len:?}");
        assert!(Params::for_difficulty(3).fuel_max < Params::for_difficulty(1).fuel_max);
    }
}
