//! A directory of demonstration episodes, one `.npz` file per seed (docs/benchmark.md §10.2),
//! and where a task's split lives under a dataset root.

use crate::episode::{Episode, Split};
use crate::EpisodeError;
use std::path::{Path, PathBuf};

/// File name of the episode collected with `seed`: `{seed:06}.npz`.
pub fn episode_file_name(seed: u64) -> String {
    format!("{seed:06}.npz")
}

/// The seed named by an episode file name, if it is one.
fn parse_episode_file_name(name: &str) -> Option<u64> {
    let digits = name.strip_suffix(".npz")?;
    if digits.len() < 6 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    let seed = digits.parse().ok()?;
    (episode_file_name(seed) == name).then_some(seed)
}

/// `<root>/<task>-<split>`: the directory of one task's split.
pub fn dataset_dir(root: &Path, task: &str, split: Split) -> PathBuf {
    root.join(format!("{task}-{split}"))
}

/// A directory of episode files, one per seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dataset {
    /// The directory.
    pub dir: PathBuf,
    /// Seeds of the episodes found, ascending.
    pub seeds: Vec<u64>,
}

impl Dataset {
    /// Lists the episode files (`<6 or more digits>.npz`) of `dir`, ignoring anything else
    /// (hidden temporary files included); fails if `dir` cannot be read.
    pub fn open(dir: &Path) -> Result<Self, EpisodeError> {
        let entries = std::fs::read_dir(dir).map_err(|e| EpisodeError::io(dir, e))?;
        let mut seeds = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|e| EpisodeError::io(dir, e))?;
            if let Some(seed) = entry.file_name().to_str().and_then(parse_episode_file_name) {
                seeds.push(seed);
            }
        }
        seeds.sort_unstable();
        Ok(Self { dir: dir.to_path_buf(), seeds })
    }

    /// Path of the episode of `seed`.
    pub fn path(&self, seed: u64) -> PathBuf {
        self.dir.join(episode_file_name(seed))
    }

    /// Reads the episode of `seed`; fails if the file's recorded seed differs from its name, or
    /// its task or split from the directory's (`<task>-<split>`, when the directory is named so).
    pub fn load(&self, seed: u64) -> Result<Episode, EpisodeError> {
        let path = self.path(seed);
        let episode = Episode::read_npz(&path)?;
        if episode.seed != seed {
            return Err(EpisodeError::dataset(
                &path,
                format!("meta.npy: seed {} does not match the file name", episode.seed),
            ));
        }
        if let Some((task, split)) = self.task_split() {
            if episode.task != task || episode.split != split {
                return Err(EpisodeError::dataset(
                    &path,
                    format!(
                        "meta.npy: task {} ({}) in a {task}-{split} dataset",
                        episode.task, episode.split
                    ),
                ));
            }
        }
        Ok(episode)
    }

    /// The task and split the directory's name says it holds, if it is `<task>-<split>`.
    pub fn task_split(&self) -> Option<(&'static str, Split)> {
        let name = self.dir.file_name()?.to_str()?;
        crate::tasks::TASKS.iter().find_map(|&task| {
            let split = name.strip_prefix(task)?.strip_prefix('-')?.parse().ok()?;
            Some((task, split))
        })
    }
}
