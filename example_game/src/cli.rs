//! Command-line arguments.

use crate::LevelSpec;
use std::path::PathBuf;

/// The usage text.
pub const USAGE: &str = "\
usage: example_game [options]

  --headless            play without a window (the bot plays); the default without a display
  --level N|FILE        shipped level 1, 2 or 3 (3 is assets/crypt.gltf), or a .gltf/.glb file (default 1)
  --seed S              a generated level from seed S (instead of --level)
  --difficulty D        difficulty of a --seed level, 1 to 3 (default 2)
  --lights N            add N dim decorative fireflies (a light-count stress test)
  --budget N            Lantern's light budget N (default 1024; 0 keeps no point or spot light)
  --no-path-lights      remove the torches, shrine and exit lights and spots (the bot should lose)
  --width W --height H  frame size (default 640x360 headless, 1280x720 windowed)
  --out DIR             where headless PNG frames go (default out/game)
  --every N             write every Nth frame (default 30), plus the last one and a strip
  --no-frames           write no PNGs
  --frames N            give up after N frames (default 14400, four minutes of game time)
  --bot                 let the bot play in the window too
  --screenshot FILE     windowed: save the frame shown after --frames N (default 300) as PNG, then quit
  --no-vsync            windowed: present as fast as possible (for measuring)
  -h, --help            this text

keys (windowed): WASD or arrows move, R restarts, Escape quits
exit status: 0 won, 1 lost, 2 bad arguments or level, 3 could not run";

/// Parsed arguments.
#[derive(Clone, Debug, PartialEq)]
pub struct Args {
    /// Force headless.
    pub headless: bool,
    /// Which level.
    pub level: LevelSpec,
    /// Fireflies.
    pub lights: usize,
    /// Light budget override.
    pub budget: Option<usize>,
    /// Keep the path lights.
    pub path_lights: bool,
    /// Frame size, if given.
    pub size: Option<(u32, u32)>,
    /// Headless output folder.
    pub out: PathBuf,
    /// Every Nth frame.
    pub every: u64,
    /// Write frames at all.
    pub frames_out: bool,
    /// Frame limit.
    pub max_frames: u64,
    /// The frame limit was given.
    pub frames_given: bool,
    /// The bot plays in the window.
    pub bot: bool,
    /// Windowed screenshot file.
    pub screenshot: Option<PathBuf>,
    /// Windowed: wait for vsync.
    pub vsync: bool,
    /// Help was asked for.
    pub help: bool,
}

impl Default for Args {
    fn default() -> Self {
        Self {
            headless: false,
            level: LevelSpec::Shipped(1),
            lights: 0,
            budget: None,
            path_lights: true,
            size: None,
            out: PathBuf::from("out/game"),
            every: 30,
            frames_out: true,
            max_frames: 60 * 240,
            frames_given: false,
            bot: false,
            screenshot: None,
            vsync: true,
            help: false,
        }
    }
}

fn number<T: std::str::FromStr>(flag: &str, v: Option<String>) -> Result<T, String>
where
    T::Err: std::fmt::Display,
{
    let v = v.ok_or_else(|| format!("{flag} needs a value"))?;
    v.parse().map_err(|e| format!("{flag} {v}: {e}"))
}

/// Parses `args` (without the program name).
pub fn parse(args: impl IntoIterator<Item = String>) -> Result<Args, String> {
    let mut a = Args::default();
    let (mut seed, mut difficulty) = (None, 2u32);
    let (mut width, mut height) = (None, None);
    let mut it = args.into_iter();
    while let Some(flag) = it.next() {
        match flag.as_str() {
            "--headless" => a.headless = true,
            "--level" => {
                let v = it.next().ok_or("--level needs a value")?;
                a.level = match v.parse::<u32>() {
                    Ok(n @ 1..=crate::SHIPPED_LEVELS) => LevelSpec::Shipped(n),
                    Ok(n) => {
                        return Err(format!(
                            "--level {n}: the shipped levels are 1 to {}",
                            crate::SHIPPED_LEVELS
                        ));
                    }
                    Err(_) => LevelSpec::File(v.into()),
                };
            }
            "--seed" => seed = Some(number::<u64>(&flag, it.next())?),
            "--difficulty" => {
                difficulty = number(&flag, it.next())?;
                if !(1..=3).contains(&difficulty) {
                    return Err(format!("--difficulty {difficulty}: expected 1, 2 or 3"));
                }
            }
            "--lights" => a.lights = number(&flag, it.next())?,
            "--budget" => a.budget = Some(number(&flag, it.next())?),
            "--no-path-lights" => a.path_lights = false,
            "--width" => width = Some(number::<u32>(&flag, it.next())?.max(1)),
            "--height" => height = Some(number::<u32>(&flag, it.next())?.max(1)),
            "--out" => a.out = it.next().ok_or("--out needs a value")?.into(),
            "--every" => a.every = number::<u64>(&flag, it.next())?.max(1),
            "--no-frames" => a.frames_out = false,
            "--frames" => {
                a.max_frames = number::<u64>(&flag, it.next())?.max(1);
                a.frames_given = true;
            }
            "--bot" => a.bot = true,
            "--screenshot" => a.screenshot = Some(it.next().ok_or("--screenshot needs a file")?.into()),
            "--no-vsync" => a.vsync = false,
            "-h" | "--help" => a.help = true,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if let Some(seed) = seed {
        a.level = LevelSpec::Seed { seed, difficulty };
    }
    a.size = match (width, height) {
        (None, None) => None,
        (w, h) => Some((w.unwrap_or(640), h.unwrap_or(360))),
    };
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(s: &str) -> Result<Args, String> {
        parse(s.split_whitespace().map(String::from))
    }

    #[test]
    fn parses_and_rejects() {
        let a = p("--headless --seed 9 --difficulty 3 --lights 10000 --budget 0 --width 320 --height 180").unwrap();
        assert!(a.headless);
        assert_eq!(a.level, LevelSpec::Seed { seed: 9, difficulty: 3 });
        assert_eq!((a.lights, a.budget, a.size), (10000, Some(0), Some((320, 180))));
        assert_eq!(p("--level 3").unwrap().level, LevelSpec::Shipped(3));
        assert_eq!(p("--level x.gltf").unwrap().level, LevelSpec::File("x.gltf".into()));
        assert!(p("--level 4").is_err());
        assert!(p("--difficulty 0").is_err());
        assert!(p("--lights many").is_err());
        assert!(p("--bogus").is_err());
        assert!(p("--seed").is_err());
        assert_eq!(p("").unwrap(), Args::default());
    }
}
