//! The safe-path game: a dark level full of pits, water and spikes, where
//! only the lights show the one safe way through.
//!
//! Torches flicker and sway along the path; some stretches are revealed only
//! by moving spot lights (a lighthouse beam, a guard's lamp, a lamp swinging
//! on a chain); the player carries a lantern whose fuel runs down and is
//! refilled at shrines; a dim moon and the ambient term set the mood and
//! fade as the level goes on. Whether the player is safe is read from the
//! lights Lantern packed for the frame on screen ([`probe`]): standing in
//! the dark too long, or stepping onto a hazard, loses; the exit wins.
//!
//! The game plays in a window or headless, where a bot plays it
//! ([`bot`], [`headless`]). Modules: [`level`] (tiles, generation, glTF
//! levels), [`scene`] (spawning), [`lights`] and [`player`] (the systems),
//! [`hud`] and [`font`] (the overlay), [`stats`] (timings), [`cli`].

pub mod bot;
pub mod cli;
pub mod font;
pub mod game;
pub mod headless;
pub mod hud;
pub mod hud_gpu;
pub mod kit;
pub mod level;
pub mod lights;
pub mod player;
pub mod probe;
pub mod rng;
pub mod scene;
pub mod stats;
pub mod window;

use bevy_app::App;
use lantern::prelude::*;
use scene::LevelSource;
use std::path::{Path, PathBuf};

/// What can stop the game from running.
#[derive(Debug, thiserror::Error)]
pub enum GameError {
    /// The level could not be made.
    #[error(transparent)]
    Level(#[from] level::LevelError),
    /// The level file could not be read.
    #[error("cannot load level {path}: {source}")]
    Gltf {
        /// The file.
        path: String,
        /// Why.
        source: lantern::gltf::GltfError,
    },
    /// Rendering or reading a frame back failed.
    #[error(transparent)]
    Render(#[from] lantern::RenderError),
    /// Writing output failed.
    #[error("{0}")]
    Io(String),
}

/// Which level to play.
#[derive(Clone, Debug, PartialEq)]
pub enum LevelSpec {
    /// One of the shipped levels, 1 to [`SHIPPED_LEVELS`].
    Shipped(u32),
    /// Generated from a seed at a difficulty.
    Seed {
        /// The seed.
        seed: u64,
        /// 1 to 3.
        difficulty: u32,
    },
    /// A glTF file.
    File(PathBuf),
}

/// How many levels ship with the game.
pub const SHIPPED_LEVELS: u32 = 3;

/// The shipped glTF level (written by `assets/make_level.py`).
pub fn crypt_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/crypt.gltf")
}

/// The seeds and difficulties of the generated shipped levels.
pub const SHIPPED_SEEDS: [(u64, u32); 2] = [(7, 1), (12, 2)];

/// Loads or generates the level.
pub fn load_level(spec: &LevelSpec) -> Result<LevelSource, GameError> {
    match spec {
        LevelSpec::Shipped(n @ 1..=2) => {
            let (seed, difficulty) = SHIPPED_SEEDS[*n as usize - 1];
            let mut l = level::generate(seed, difficulty)?;
            l.name = format!("LEVEL {n}: SEED {seed}, DIFFICULTY {difficulty}");
            Ok(LevelSource::Generated(l))
        }
        LevelSpec::Shipped(_) => load_file(&crypt_path(), "LEVEL 3: THE CRYPT (GLTF)"),
        LevelSpec::Seed { seed, difficulty } => {
            let mut l = level::generate(*seed, *difficulty)?;
            l.name = format!("SEED {seed}, DIFFICULTY {difficulty}");
            Ok(LevelSource::Generated(l))
        }
        LevelSpec::File(p) => {
            let name = p
                .file_stem()
                .map_or("LEVEL".into(), |s| s.to_string_lossy().to_uppercase());
            load_file(p, &name)
        }
    }
}

fn load_file(path: &Path, name: &str) -> Result<LevelSource, GameError> {
    let scene = lantern::gltf::load(path).map_err(|source| GameError::Gltf {
        path: path.display().to_string(),
        source,
    })?;
    let (level, rigs) = level::gltf::from_scene(&scene, name)?;
    Ok(LevelSource::Gltf {
        level,
        rigs,
        scene: Box::new(scene),
    })
}

/// An app with Lantern (as `plugin` configures it), the game, and the level spawned.
/// `budget` overrides Lantern's light budget N.
pub fn build_app(source: &LevelSource, cfg: game::GameConfig, plugin: LanternPlugin, budget: Option<usize>) -> App {
    let mut app = App::new();
    app.add_plugins(plugin);
    configure(&mut app, source, cfg, budget);
    app
}

/// Adds the game to an app that already has Lantern, and spawns the level.
pub fn configure(app: &mut App, source: &LevelSource, cfg: game::GameConfig, budget: Option<usize>) {
    app.add_plugins(game::GamePlugin);
    if let Some(n) = budget {
        app.world_mut().resource_mut::<LightingSettings>().max_lights = n;
    }
    scene::spawn_level(app.world_mut(), source, &cfg);
    app.insert_resource(cfg);
}
