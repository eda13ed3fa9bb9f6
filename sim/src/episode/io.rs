//! Reading and writing datasets: gzip JSON files, atomic writes, validation, and JSON errors
//! located to the episode or goal (and field) they occur in.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::fmt;
use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::read::MultiGzDecoder;
use flate2::write::GzEncoder;
use serde::de::{
    self, DeserializeOwned, DeserializeSeed, IgnoredAny, MapAccess, SeqAccess, Visitor,
};
use serde::{Deserializer, Serialize};
use serde_json::Value;

use super::error::{EpisodeError, InvalidValue, JsonError, Location, Problem};
use super::types::{Episode, Goal, ImageGoal, SceneContent, SplitFile};
use super::validate::{Checks, check_episode, check_goal};

/// File extension of every dataset file.
pub const EXTENSION: &str = ".json.gz";

/// Name of the folder of per-scene content files inside a split folder.
pub const CONTENT_DIR: &str = "content";

/// A split of an InstanceImageNav dataset in memory: all episodes and all goals.
///
/// On disk (habitat's layout) it is `{root}/{split}/{split}.json.gz` holding
/// `{"episodes": []}` and one `{root}/{split}/content/{scene}.json.gz` per scene holding
/// `{"goals": {...}, "episodes": [...]}`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EpisodeDataset {
    /// Episodes, grouped by scene in the order [`EpisodeDataset::read`] returns them.
    pub episodes: Vec<Episode>,
    /// Goals keyed `"<scene basename>_<object id>"`, over all scenes.
    pub goals: BTreeMap<String, Goal>,
}

impl EpisodeDataset {
    /// Reads a split with structural checks only; see [`EpisodeDataset::read_with`].
    pub fn read(path: impl AsRef<Path>) -> Result<Self, EpisodeError> {
        Self::read_with(path, &Checks::new())
    }

    /// Reads a split from its folder `{root}/{split}` or its split file
    /// `{root}/{split}/{split}.json.gz`, then every `content/*.json.gz` beside it in file-name
    /// order, and validates it with `checks`. Episodes come out in file order: grouped by scene,
    /// scenes sorted by basename (the order [`EpisodeDataset::write`] produces).
    pub fn read_with(path: impl AsRef<Path>, checks: &Checks<'_>) -> Result<Self, EpisodeError> {
        let split_file = split_file_of(path.as_ref())?;
        let dir = split_file.parent().unwrap_or(Path::new("."));
        let mut files = vec![(
            split_file.clone(),
            read_json::<SplitFile>(&split_file, false)?,
        )];
        let content_dir = dir.join(CONTENT_DIR);
        if content_dir.is_dir() {
            for path in list_content(&content_dir)? {
                let content: SplitFile = read_json(&path, true)?;
                files.push((path, content));
            }
        }
        let mut goals: BTreeMap<String, Goal> = BTreeMap::new();
        let mut goal_file: BTreeMap<String, PathBuf> = BTreeMap::new();
        for (path, file) in &mut files {
            for (key, goal) in std::mem::take(&mut file.goals) {
                if let Some(first) = goal_file.get(&key) {
                    return Err(EpisodeError::Invalid(Box::new(InvalidValue {
                        path: path.clone(),
                        location: Location::Goal { key },
                        field: "goals".into(),
                        problem: Problem::DuplicateGoal {
                            first: first.clone(),
                        },
                    })));
                }
                check_goal(path, &key, &goal, checks)?;
                goal_file.insert(key.clone(), path.clone());
                goals.insert(key, goal);
            }
        }
        let mut seen = HashSet::new();
        let mut episodes = Vec::new();
        for (path, file) in files {
            for (index, episode) in file.episodes.into_iter().enumerate() {
                check_episode(&path, index, &episode, &goals, checks)?;
                check_unique(&path, index, &episode, &mut seen)?;
                episodes.push(episode);
            }
        }
        Ok(EpisodeDataset { episodes, goals })
    }

    /// Writes the split as `{root}/{split}/{split}.json.gz` (`{"episodes": []}`) and one
    /// `content/{scene}.json.gz` per scene basename (goals grouped by their key's scene, episodes
    /// by their `scene_id`, in dataset order). Validates structurally first and writes nothing
    /// if that fails. Each file is written atomically (temporary file, then rename); `.json.gz`
    /// files in `content/` that belong to no scene of the dataset are removed, so that a later
    /// read sees exactly this dataset. Output is deterministic (sorted goals, gzip without a
    /// time stamp). Returns the split file's path.
    pub fn write(&self, root: impl AsRef<Path>, split: &str) -> Result<PathBuf, EpisodeError> {
        let dir = root.as_ref().join(split);
        let split_file = dir.join(format!("{split}{EXTENSION}"));
        if split.is_empty() || split.contains(['/', '\\']) {
            return Err(EpisodeError::NotADataset {
                path: split_file,
                reason: format!("split name {split:?} must be a plain file name"),
            });
        }
        let content_dir = dir.join(CONTENT_DIR);
        let scenes = self.by_scene();
        let checks = Checks::new();
        for (scene, content) in &scenes {
            content.validate(&content_path(&content_dir, scene), &checks)?;
        }
        fs::create_dir_all(&content_dir).map_err(|source| EpisodeError::Io {
            path: content_dir.clone(),
            error: source,
        })?;
        let mut written = BTreeSet::new();
        for (scene, content) in &scenes {
            let path = content_path(&content_dir, scene);
            write_json(&path, content)?;
            written.insert(path);
        }
        for stale in list_content(&content_dir)? {
            if !written.contains(&stale) {
                fs::remove_file(&stale).map_err(|source| EpisodeError::Io {
                    path: stale.clone(),
                    error: source,
                })?;
            }
        }
        write_json(&split_file, &SplitFile::default())?;
        Ok(split_file)
    }

    /// The dataset split into per-scene content, keyed by scene basename: episodes by their
    /// `scene_id`, goals by the scene in their key (`<scene>_<object_id>`; a key that does not
    /// end in its object id goes whole, and fails validation).
    pub fn by_scene(&self) -> BTreeMap<String, SceneContent> {
        let mut scenes: BTreeMap<String, SceneContent> = BTreeMap::new();
        for episode in &self.episodes {
            let scene = scenes.entry(episode.scene_name().to_string()).or_default();
            scene.episodes.push(episode.clone());
        }
        for (key, goal) in &self.goals {
            let scene = goal_scene(key, goal).unwrap_or(key);
            let content = scenes.entry(scene.to_string()).or_default();
            content.goals.insert(key.clone(), goal.clone());
        }
        scenes
    }

    /// Validates the dataset in memory (errors name the content file it would be written to,
    /// under a root named `<memory>`).
    pub fn validate(&self, checks: &Checks<'_>) -> Result<(), EpisodeError> {
        let content_dir = Path::new("<memory>").join(CONTENT_DIR);
        for (scene, content) in self.by_scene() {
            content.validate(&content_path(&content_dir, &scene), checks)?;
        }
        Ok(())
    }

    /// The goal an episode targets, from [`Episode::goal_key`] (or its inline goal if the
    /// episode carries one, as non-InstanceImageNav habitat files do).
    pub fn goal<'a>(&'a self, episode: &'a Episode) -> Option<&'a Goal> {
        self.goals
            .get(&episode.goal_key())
            .or_else(|| episode.goals.first())
    }

    /// The goal an episode targets and the image the agent is shown.
    pub fn goal_and_image<'a>(&'a self, episode: &'a Episode) -> Option<(&'a Goal, &'a ImageGoal)> {
        let goal = self.goal(episode)?;
        Some((goal, episode.goal_image(goal)?))
    }

    /// Scene basenames of the episodes, sorted.
    pub fn scene_names(&self) -> BTreeSet<&str> {
        self.episodes.iter().map(|e| e.scene_name()).collect()
    }
}

impl SceneContent {
    /// Reads one content file and validates it on its own (episodes must find their goals in
    /// this file).
    pub fn read(path: impl AsRef<Path>, checks: &Checks<'_>) -> Result<Self, EpisodeError> {
        let path = path.as_ref();
        let content: SplitFile = read_json(path, true)?;
        let content = SceneContent {
            goals: content.goals,
            episodes: content.episodes,
        };
        content.validate(path, checks)?;
        Ok(content)
    }

    /// Validates goals and episodes; errors name `path`.
    pub fn validate(&self, path: &Path, checks: &Checks<'_>) -> Result<(), EpisodeError> {
        for (key, goal) in &self.goals {
            check_goal(path, key, goal, checks)?;
        }
        let mut seen = HashSet::new();
        for (index, episode) in self.episodes.iter().enumerate() {
            check_episode(path, index, episode, &self.goals, checks)?;
            check_unique(path, index, episode, &mut seen)?;
        }
        Ok(())
    }

    /// Validates structurally, then writes the file atomically (gzip JSON).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), EpisodeError> {
        let path = path.as_ref();
        self.validate(path, &Checks::new())?;
        write_json(path, self)
    }
}

fn check_unique(
    path: &Path,
    index: usize,
    episode: &Episode,
    seen: &mut HashSet<(String, String)>,
) -> Result<(), EpisodeError> {
    if seen.insert((episode.scene_name().to_string(), episode.episode_id.clone())) {
        return Ok(());
    }
    Err(EpisodeError::Invalid(Box::new(InvalidValue {
        path: path.to_path_buf(),
        location: Location::Episode {
            index,
            episode_id: episode.episode_id.clone(),
        },
        field: "episode_id".into(),
        problem: Problem::DuplicateEpisode,
    })))
}

fn goal_scene<'k>(key: &'k str, goal: &Goal) -> Option<&'k str> {
    key.strip_suffix(&format!("_{}", goal.object_id))
}

fn content_path(content_dir: &Path, scene: &str) -> PathBuf {
    content_dir.join(format!("{scene}{EXTENSION}"))
}

/// The split file for a split folder or a split file.
fn split_file_of(path: &Path) -> Result<PathBuf, EpisodeError> {
    if path.is_dir() {
        let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
            return Err(EpisodeError::NotADataset {
                path: path.to_path_buf(),
                reason: "a split folder needs a UTF-8 name".into(),
            });
        };
        let file = path.join(format!("{name}{EXTENSION}"));
        if !file.is_file() {
            return Err(EpisodeError::NotADataset {
                path: path.to_path_buf(),
                reason: format!("no split file {name}{EXTENSION} in this folder"),
            });
        }
        Ok(file)
    } else if path.is_file() {
        Ok(path.to_path_buf())
    } else {
        Err(EpisodeError::NotADataset {
            path: path.to_path_buf(),
            reason: "no such split folder or file".into(),
        })
    }
}

/// `*.json.gz` files of a content folder, sorted by name.
fn list_content(dir: &Path) -> Result<Vec<PathBuf>, EpisodeError> {
    let io_err = |source| EpisodeError::Io {
        path: dir.to_path_buf(),
        error: source,
    };
    let mut files = Vec::new();
    for entry in fs::read_dir(dir).map_err(io_err)? {
        let path = entry.map_err(io_err)?.path();
        let is_content = path
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| n.ends_with(EXTENSION) && !n.starts_with('.'));
        if is_content && path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// Reads a gzip (or, without the gzip magic, plain) JSON file.
fn read_text(path: &Path) -> Result<String, EpisodeError> {
    let io_err = |source| EpisodeError::Io {
        path: path.to_path_buf(),
        error: source,
    };
    let bytes = fs::read(path).map_err(io_err)?;
    if bytes.starts_with(&[0x1f, 0x8b]) {
        let mut text = String::new();
        MultiGzDecoder::new(bytes.as_slice())
            .read_to_string(&mut text)
            .map_err(io_err)?;
        Ok(text)
    } else {
        String::from_utf8(bytes)
            .map_err(|e| io_err(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))
    }
}

/// Writes `value` as compact JSON, gzip-compressed, atomically ([`ieve_io::write_atomic`]: a
/// temporary file beside `path`, fsynced, then renamed over `path`).
fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), EpisodeError> {
    let io_err = |source| EpisodeError::Io {
        path: path.to_path_buf(),
        error: source,
    };
    let json = serde_json::to_vec(value).map_err(|e| io_err(std::io::Error::other(e)))?;
    let mut gz = GzEncoder::new(Vec::new(), Compression::new(6));
    gz.write_all(&json).map_err(io_err)?;
    let bytes = gz.finish().map_err(io_err)?;
    ieve_io::write_atomic(path, &bytes).map_err(|e| match e.into_io() {
        Ok((path, error)) => EpisodeError::Io { path, error },
        Err(e) => io_err(std::io::Error::other(e.kind.to_string())),
    })
}

/// Parses a split or content file. Goals and episodes are parsed one at a time so that a JSON
/// error can be attributed to the episode or goal it occurs in.
fn read_json<T: From<SplitFile>>(path: &Path, require_goals: bool) -> Result<T, EpisodeError> {
    let text = read_text(path)?;
    let tracker = Tracker::default();
    let mut de = serde_json::Deserializer::from_str(&text);
    let parsed = ContentSeed {
        tracker: &tracker,
        require_goals,
    }
    .deserialize(&mut de)
    .and_then(|c| de.end().map(|()| c));
    match parsed {
        Ok(content) => Ok(content.into()),
        Err(e) => Err(json_error(path, &text, &e, tracker.current.into_inner())),
    }
}

fn json_error(
    path: &Path,
    text: &str,
    e: &serde_json::Error,
    location: Option<Location>,
) -> EpisodeError {
    let (line, column, message) = ieve_io::json::located(e);
    let (location, field) = match location {
        Some(loc) => attribute(text, loc),
        None => (None, None),
    };
    EpisodeError::Json(Box::new(JsonError {
        path: path.to_path_buf(),
        line,
        column,
        location,
        field,
        message,
        snippet: snippet(text, line, column),
    }))
}

/// Fills in the episode id and finds the failing field, by re-reading the file as untyped
/// JSON (possible for type errors, not for syntax errors).
#[expect(
    clippy::disallowed_methods,
    reason = "an untyped re-read whose error is dropped: the typed read's error is the one reported"
)]
fn attribute(text: &str, location: Location) -> (Option<Location>, Option<String>) {
    let root: Option<Value> = serde_json::from_str(text).ok();
    match location {
        Location::Episode { index, episode_id } => {
            let value = root
                .as_ref()
                .and_then(|r| r.get("episodes"))
                .and_then(|e| e.get(index));
            let episode_id = value
                .and_then(|v| v.get("episode_id"))
                .map(|id| match id {
                    Value::String(s) => s.clone(),
                    other => other.to_string(),
                })
                .unwrap_or(if episode_id.is_empty() {
                    "?".to_string()
                } else {
                    episode_id
                });
            let field = value.and_then(probe_episode);
            (Some(Location::Episode { index, episode_id }), field)
        }
        Location::Goal { key } => {
            let value = root
                .as_ref()
                .and_then(|r| r.get("goals"))
                .and_then(|g| g.get(&key));
            let field = value.and_then(probe_goal);
            (Some(Location::Goal { key }), field)
        }
        Location::File => (None, None),
    }
}

/// The part of the text around a serde_json position (1-based line and column).
fn snippet(text: &str, line: usize, column: usize) -> String {
    let Some(line_text) = text.lines().nth(line.saturating_sub(1)) else {
        return String::new();
    };
    let at = column.saturating_sub(1).min(line_text.len());
    let mut lo = at.saturating_sub(48);
    let mut hi = (at + 16).min(line_text.len());
    while !line_text.is_char_boundary(lo) {
        lo -= 1;
    }
    while !line_text.is_char_boundary(hi) {
        hi += 1;
    }
    line_text[lo..hi].to_string()
}

/// The first field of `obj` that is missing or does not parse as `T`.
fn probe<T: DeserializeOwned>(obj: &Value, field: &str, path: &str) -> Option<String> {
    let name = if path.is_empty() {
        field.to_string()
    } else {
        format!("{path}.{field}")
    };
    match obj.get(field) {
        None => Some(name),
        Some(v) => T::deserialize(v).err().map(|_| name),
    }
}

fn probe_episode(v: &Value) -> Option<String> {
    probe::<String>(v, "episode_id", "")
        .or_else(|| probe::<String>(v, "scene_id", ""))
        .or_else(|| probe::<[f32; 3]>(v, "start_position", ""))
        .or_else(|| probe::<[f32; 4]>(v, "start_rotation", ""))
        .or_else(|| probe::<Value>(v, "info", ""))
        .or_else(|| {
            let info = v.get("info")?;
            probe::<f32>(info, "geodesic_distance", "info")
                .or_else(|| probe::<f32>(info, "euclidean_distance", "info"))
        })
        .or_else(|| {
            v.get("goals")
                .and_then(|_| probe::<Vec<Goal>>(v, "goals", ""))
        })
        .or_else(|| probe::<String>(v, "object_category", ""))
        .or_else(|| probe::<String>(v, "goal_object_id", ""))
        .or_else(|| probe::<u32>(v, "goal_image_id", ""))
}

fn probe_goal(v: &Value) -> Option<String> {
    probe::<[f32; 3]>(v, "position", "")
        .or_else(|| probe::<u32>(v, "object_id", ""))
        .or_else(|| probe::<String>(v, "object_name", ""))
        .or_else(|| probe::<String>(v, "object_category", ""))
        .or_else(|| probe::<f32>(v, "object_surface_area", ""))
        .or_else(|| probe_list(v, "view_points", probe_view_point))
        .or_else(|| probe_list(v, "image_goals", probe_image_goal))
}

fn probe_list(v: &Value, field: &str, each: fn(&Value, &str) -> Option<String>) -> Option<String> {
    match v.get(field) {
        Some(Value::Array(items)) => items
            .iter()
            .enumerate()
            .find_map(|(i, item)| each(item, &format!("{field}[{i}]"))),
        _ => Some(field.to_string()),
    }
}

fn probe_view_point(v: &Value, path: &str) -> Option<String> {
    let state_path = format!("{path}.agent_state");
    match v.get("agent_state") {
        None => Some(state_path),
        Some(state) => probe::<[f32; 3]>(state, "position", &state_path)
            .or_else(|| probe::<[f32; 4]>(state, "rotation", &state_path)),
    }
    .or_else(|| probe::<f32>(v, "iou", path))
}

fn probe_image_goal(v: &Value, path: &str) -> Option<String> {
    probe::<[f32; 3]>(v, "position", path)
        .or_else(|| probe::<[f32; 4]>(v, "rotation", path))
        .or_else(|| probe::<f32>(v, "frame_coverage", path))
        .or_else(|| probe::<f32>(v, "object_coverage", path))
        .or_else(|| probe::<f32>(v, "hfov", path))
        .or_else(|| probe::<[u32; 2]>(v, "image_dimensions", path))
}

impl From<SplitFile> for SceneContent {
    fn from(f: SplitFile) -> Self {
        SceneContent {
            goals: f.goals,
            episodes: f.episodes,
        }
    }
}

/// Where the streaming parse is: the goal or episode being parsed.
#[derive(Default)]
struct Tracker {
    current: RefCell<Option<Location>>,
}

impl Tracker {
    fn set(&self, location: Option<Location>) {
        *self.current.borrow_mut() = location;
    }
}

/// Parses `{"goals": {...}, "episodes": [...]}` (goals optional unless `require_goals`),
/// telling the tracker which goal or episode it is in.
struct ContentSeed<'t> {
    tracker: &'t Tracker,
    require_goals: bool,
}

impl<'de> DeserializeSeed<'de> for ContentSeed<'_> {
    type Value = SplitFile;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<SplitFile, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for ContentSeed<'_> {
    type Value = SplitFile;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an object with \"episodes\" (and \"goals\")")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<SplitFile, A::Error> {
        let mut goals = None;
        let mut episodes = None;
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "goals" if goals.is_none() => {
                    goals = Some(map.next_value_seed(GoalsSeed(self.tracker))?)
                }
                "episodes" if episodes.is_none() => {
                    episodes = Some(map.next_value_seed(EpisodesSeed(self.tracker))?)
                }
                "goals" | "episodes" => {
                    return Err(de::Error::custom(format!("duplicate field `{key}`")));
                }
                _ => {
                    map.next_value::<IgnoredAny>()?;
                }
            }
        }
        self.tracker.set(None);
        let episodes = episodes.ok_or_else(|| de::Error::missing_field("episodes"))?;
        let goals = match goals {
            Some(g) => g,
            None if self.require_goals => return Err(de::Error::missing_field("goals")),
            None => BTreeMap::new(),
        };
        Ok(SplitFile { episodes, goals })
    }
}

struct GoalsSeed<'t>(&'t Tracker);

impl<'de> DeserializeSeed<'de> for GoalsSeed<'_> {
    type Value = BTreeMap<String, Goal>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_map(self)
    }
}

impl<'de> Visitor<'de> for GoalsSeed<'_> {
    type Value = BTreeMap<String, Goal>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a map of goal key to goal")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut goals = BTreeMap::new();
        while let Some(key) = map.next_key::<String>()? {
            self.0.set(Some(Location::Goal { key: key.clone() }));
            let goal: Goal = map.next_value()?;
            if goals.insert(key.clone(), goal).is_some() {
                return Err(de::Error::custom(format!("duplicate goal key {key:?}")));
            }
        }
        self.0.set(None);
        Ok(goals)
    }
}

struct EpisodesSeed<'t>(&'t Tracker);

impl<'de> DeserializeSeed<'de> for EpisodesSeed<'_> {
    type Value = Vec<Episode>;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for EpisodesSeed<'_> {
    type Value = Vec<Episode>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a list of episodes")
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut episodes = Vec::new();
        loop {
            self.0.set(Some(Location::Episode {
                index: episodes.len(),
                episode_id: String::new(),
            }));
            match seq.next_element::<Episode>()? {
                Some(e) => episodes.push(e),
                None => break,
            }
        }
        self.0.set(None);
        Ok(episodes)
    }
}
