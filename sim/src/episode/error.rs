//! Errors of reading, validating and writing episode datasets. Every error names the file; an
//! invalid value also names where in it (episode id or goal key) and the field.

use std::fmt;
use std::io;
use std::path::PathBuf;

/// Where in a file a problem was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Location {
    /// The file as a whole.
    File,
    /// The episode with this id, at this index of the file's `episodes` list.
    Episode { index: usize, episode_id: String },
    /// The goal with this key in the file's `goals` map.
    Goal { key: String },
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File => f.write_str("file"),
            Location::Episode { index, episode_id } => {
                write!(f, "episode {episode_id:?} (episodes[{index}])")
            }
            Location::Goal { key } => write!(f, "goal {key:?}"),
        }
    }
}

/// What is wrong with a field.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    /// `scene_id` does not resolve to a known scene.
    UnknownScene { scene_id: String },
    /// No goal under the episode's goal key.
    MissingGoal { key: String },
    /// The goal object id is not an instance of the scene's annotation.
    UnknownObject { object_id: u32, scene: String },
    /// `goal_object_id` is not a decimal integer.
    BadObjectId { value: String },
    /// The episode's `goal_object_id` and its goal's `object_id` differ.
    ObjectIdMismatch { episode: String, goal: u32 },
    /// A goal's key does not end in `_<object_id>`.
    GoalKeyMismatch { object_id: u32 },
    /// A category name that is none of the six IIN categories.
    UnknownCategory { name: String },
    /// A category that differs from the goal's or the annotation's.
    CategoryMismatch { expected: String, found: String },
    /// A quaternion whose norm is not 1 (within the tolerance).
    NonUnitQuaternion { norm: f32 },
    /// A start rotation with x or z components: not a rotation about +y.
    NotAboutUp { rotation: [f32; 4] },
    /// `goal_image_id` does not index the goal's `image_goals`.
    GoalImageOutOfRange {
        goal_image_id: u32,
        image_goals: usize,
    },
    /// A NaN or infinite number.
    NotFinite { value: f32 },
    /// A number outside its valid range.
    OutOfRange { value: f32, expected: &'static str },
    /// A goal without view points (success is undefined).
    NoViewPoints,
    /// A second episode with the same id in the same scene.
    DuplicateEpisode,
    /// A second goal with the same key, the first in this file.
    DuplicateGoal { first: PathBuf },
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Problem::UnknownScene { scene_id } => write!(f, "unknown scene {scene_id:?}"),
            Problem::MissingGoal { key } => {
                write!(f, "no goal {key:?} in the content file's goals")
            }
            Problem::UnknownObject { object_id, scene } => {
                write!(f, "object id {object_id} is no instance of scene {scene:?}")
            }
            Problem::BadObjectId { value } => write!(f, "{value:?} is not an integer id"),
            Problem::ObjectIdMismatch { episode, goal } => {
                write!(
                    f,
                    "episode names object {episode:?}, its goal object {goal}"
                )
            }
            Problem::GoalKeyMismatch { object_id } => {
                write!(
                    f,
                    "key does not end in \"_{object_id}\" (the goal's object_id)"
                )
            }
            Problem::UnknownCategory { name } => write!(
                f,
                "unknown category {name:?} (expected chair, sofa, plant, bed, toilet or tv_monitor)"
            ),
            Problem::CategoryMismatch { expected, found } => {
                write!(f, "category {found:?}, expected {expected:?}")
            }
            Problem::NonUnitQuaternion { norm } => {
                write!(f, "quaternion is not unit (norm {norm})")
            }
            Problem::NotAboutUp { rotation } => {
                write!(f, "{rotation:?} is not a rotation about +y only")
            }
            Problem::GoalImageOutOfRange {
                goal_image_id,
                image_goals,
            } => write!(
                f,
                "goal_image_id {goal_image_id} out of range (the goal has {image_goals} image goals)"
            ),
            Problem::NotFinite { value } => write!(f, "{value} is not a finite number"),
            Problem::OutOfRange { value, expected } => {
                write!(f, "{value} out of range (expected {expected})")
            }
            Problem::NoViewPoints => f.write_str("the goal has no view points"),
            Problem::DuplicateEpisode => f.write_str("duplicate episode id in this scene"),
            Problem::DuplicateGoal { first } => {
                write!(f, "duplicate goal key (first in {})", first.display())
            }
        }
    }
}

/// An error of reading, validating or writing an episode dataset.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeError {
    /// The file could not be read, written or decompressed.
    #[error("{}: {error}", path.display())]
    Io { path: PathBuf, error: io::Error },
    /// The JSON is malformed or a field has the wrong type.
    #[error(transparent)]
    Json(Box<JsonError>),
    /// A value parsed but is invalid.
    #[error(transparent)]
    Invalid(Box<InvalidValue>),
    /// The path is neither a split directory nor a split file.
    #[error("{}: {reason}", path.display())]
    NotADataset { path: PathBuf, reason: String },
}

/// Malformed JSON or a field of the wrong type.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "{}: malformed JSON at line {line}, column {column}{}: {message} (near {snippet:?})",
    path.display(),
    at(location, field)
)]
pub struct JsonError {
    /// The file.
    pub path: PathBuf,
    /// serde_json's line (1-based, in the decompressed text).
    pub line: usize,
    /// serde_json's column (1-based).
    pub column: usize,
    /// The episode or goal being parsed, if the error lies inside one (for a syntax error the
    /// episode id is `"?"`).
    pub location: Option<Location>,
    /// The first field of that episode or goal that is missing or of the wrong type, when the
    /// file is otherwise valid JSON.
    pub field: Option<String>,
    /// serde_json's message without its position.
    pub message: String,
    /// The text just before and after the position.
    pub snippet: String,
}

/// A value that parsed but is invalid.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}: {location}: {field}: {problem}", path.display())]
pub struct InvalidValue {
    /// The file (on write: the file it would have been written to).
    pub path: PathBuf,
    /// The episode or goal.
    pub location: Location,
    /// Field path within the episode or goal, e.g. `view_points[3].agent_state.rotation`.
    pub field: String,
    /// What is wrong.
    pub problem: Problem,
}

fn at(location: &Option<Location>, field: &Option<String>) -> String {
    match (location, field) {
        (Some(l), Some(f)) => format!(" in {l}, field {f}"),
        (Some(l), None) => format!(" in {l}"),
        (None, Some(f)) => format!(", field {f}"),
        (None, None) => String::new(),
    }
}

impl EpisodeError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            EpisodeError::Io { path, .. } | EpisodeError::NotADataset { path, .. } => path,
            EpisodeError::Json(e) => &e.path,
            EpisodeError::Invalid(e) => &e.path,
        }
    }

    /// The problem of an [`EpisodeError::Invalid`].
    pub fn problem(&self) -> Option<&Problem> {
        match self {
            EpisodeError::Invalid(e) => Some(&e.problem),
            _ => None,
        }
    }
}
