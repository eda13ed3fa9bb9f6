//! What a dataset folder holds, as serde types, and the small I/O helpers every stage shares
//! (PNG decoding; the file rules themselves are `ieve_io`'s: atomic writes, PNG encoding, JSON
//! errors naming the field, JSON lines).
//!
//! ```text
//! <data>/spec.json                  GenerateConfig: the spec, split, houses, anchor count
//! <data>/anchors.jsonl              one AnchorInfo per anchor, in plan order
//! <data>/index.jsonl                one IndexRow per view, anchors in plan order
//! <data>/summary.json               GenerateSummary: counts per level and label, shortfalls
//! <data>/goals/<scene>.json         the goals anchors were drawn from (cached for resuming)
//! <data>/anchors/<anchor>/anchor.png, anchor_mask.png      the goal image and its ids
//! <data>/anchors/<anchor>/<level>_<pos|neg>_<k>.png, …_mask.png
//! <data>/anchors/<anchor>/seq_<goal|lookalike-id>_<step>.png, …_mask.png   (--sequences)
//! <data>/anchors/<anchor>/record.json                      AnchorRecord: written last
//! ```
//!
//! Masks are 16-bit grayscale PNGs of instance ids (0 = nothing); image paths in the index are
//! relative to the dataset folder.

use std::path::Path;

use ieve_scenes::{Category, Split};
use serde::{Deserialize, Serialize, de::DeserializeOwned};

use crate::ReidError;
use crate::spec::{Label, Level, NegativeKind, ReidSpec};

/// Format tag of `record.json` and of the generation summary.
pub const RECORD_FORMAT: &str = "ieve-reid-record/1";

/// What `spec.json` holds: everything that fixes the dataset's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenerateConfig {
    pub split: Split,
    /// House names in plan order, e.g. `train-000`.
    pub houses: Vec<String>,
    /// Anchors requested over all houses (spread round-robin).
    pub anchors: usize,
    /// Where the goals came from: an episode split folder, or `sampled` (the episode
    /// generator's goal sampling with its per-house seed).
    pub goals_source: String,
    pub spec: ReidSpec,
}

/// One anchor: a goal image of a goal instance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnchorInfo {
    /// `<scene>_<object id>_<image goal index>`.
    pub anchor: String,
    pub scene: String,
    pub target_id: u32,
    pub target_name: String,
    pub category: Category,
    /// Other instances of the target's category in the house.
    pub lookalike_ids: Vec<u32>,
    /// Index of the image goal in the goal's `image_goals`.
    pub image_goal_index: usize,
    /// The goal camera: position (m), rotation `[x, y, z, w]`, hfov (degrees).
    pub camera_position: [f32; 3],
    pub camera_rotation: [f32; 4],
    pub hfov_deg: f32,
    /// Relative paths of the goal image and its id mask.
    pub image: String,
    pub mask: String,
    /// Share of the goal image's pixels showing the target.
    pub target_share: f32,
}

/// One view of the dataset (a line of `index.jsonl`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IndexRow {
    pub anchor: String,
    pub scene: String,
    /// Relative paths of the RGB image and its id mask.
    pub image: String,
    pub mask: String,
    pub label: Label,
    pub level: Level,
    /// The level's distance: horizontal, robot position to the judged object's box footprint
    /// (the target for positives and random negatives, the look-alike for look-alike
    /// negatives), m.
    pub distance_m: f32,
    /// The same distance to the target, m.
    pub target_distance_m: f32,
    pub target_id: u32,
    /// Negatives only: how the view was drawn.
    pub negative_kind: Option<NegativeKind>,
    /// The object an agent would judge: the target for positives; the look-alike faced; for a
    /// random negative the largest visible instance of the target's category, if any.
    pub candidate_id: Option<u32>,
    /// Share of the frame showing the candidate (0 when there is none).
    pub candidate_share: f32,
    /// Share of the frame showing the target (0 for negatives, checked on the full mask).
    pub target_share: f32,
    /// Instance ids in the view, ascending (0 excluded).
    pub visible_ids: Vec<u32>,
    /// Robot position (floor), m; heading and camera pitch, degrees.
    pub position: [f32; 3],
    pub yaw_deg: f32,
    pub pitch_deg: f32,
    /// Approach sequences only: `<anchor>/goal` or `<anchor>/lookalike-<id>`, and the view's
    /// step along the approach (0 at the start; steps whose view misses the object are absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<u32>,
}

/// Slots of one anchor that could not be filled within the tries.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shortfall {
    pub level: Option<Level>,
    pub positives: usize,
    pub negatives: usize,
    /// Look-alike slots filled with random negatives instead.
    pub lookalike_fallbacks: usize,
}

/// Everything generated for one anchor (`anchors/<anchor>/record.json`, written last: its
/// presence marks the anchor complete).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnchorRecord {
    pub format: String,
    /// Fingerprint of the config that made it (a mismatch means regenerate).
    pub config_hash: u64,
    pub anchor: AnchorInfo,
    pub rows: Vec<IndexRow>,
    pub shortfalls: Vec<Shortfall>,
    /// Viewpoints tried (position draws), and id renders made, for the yield figures.
    pub tries: u64,
    pub screen_renders: u64,
    pub seconds: f64,
}

/// Counts of a generated dataset (`summary.json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GenerateSummary {
    pub format: String,
    pub split: Option<Split>,
    pub houses: usize,
    pub anchors: usize,
    pub images: usize,
    /// `[level][label]` counts: `"easy": {"positive": 10, "negative": 10}`.
    pub per_level: std::collections::BTreeMap<String, std::collections::BTreeMap<String, usize>>,
    pub lookalike_negatives: usize,
    pub random_negatives: usize,
    pub missing_positives: usize,
    pub missing_negatives: usize,
    pub lookalike_fallbacks: usize,
    /// Anchors generated by this run and anchors found complete.
    pub generated_now: usize,
    pub resumed: usize,
    /// Houses skipped (no goal), with the reason.
    pub skipped_houses: Vec<String>,
    pub seconds: f64,
}

pub(crate) fn io_err(path: &Path, source: std::io::Error) -> ReidError {
    ReidError::Io {
        path: path.to_path_buf(),
        error: source,
    }
}

/// Writes a file atomically ([`ieve_io::write_atomic`]: a temporary file in the same folder,
/// fsynced, then renamed).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReidError> {
    Ok(ieve_io::write_atomic(path, bytes)?)
}

/// Writes `value` as pretty JSON and a final newline, atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), ReidError> {
    Ok(ieve_io::json::write_pretty(path, value)?)
}

/// Reads a JSON file; an error names the file, the field path, the line and the column.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, ReidError> {
    Ok(ieve_io::json::read(path)?)
}

/// Writes `rows` as JSON lines, atomically.
pub fn write_jsonl<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), ReidError> {
    Ok(ieve_io::jsonl::write(path, rows)?)
}

/// Reads a JSON-lines file written whole; a bad line is an error naming the file and line.
pub fn read_jsonl<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, ReidError> {
    Ok(ieve_io::jsonl::read_strict(path)?)
}

/// Encodes RGB8 rows as PNG and writes them atomically ([`ieve_io::png::write`]).
pub fn write_rgb_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), ReidError> {
    Ok(ieve_io::png::write(
        path,
        width,
        height,
        ieve_io::png::Pixels::Rgb8(rgb),
    )?)
}

/// Writes instance ids as a 16-bit grayscale PNG; an id above 65535 is an error.
pub fn write_mask_png(path: &Path, width: u32, height: u32, ids: &[u32]) -> Result<(), ReidError> {
    let mut data = Vec::with_capacity(ids.len());
    for &id in ids {
        data.push(u16::try_from(id).map_err(|_| ReidError::Image {
            path: path.to_path_buf(),
            message: format!("instance id {id} does not fit a 16-bit mask"),
        })?);
    }
    Ok(ieve_io::png::write(
        path,
        width,
        height,
        ieve_io::png::Pixels::Gray16(&data),
    )?)
}

/// An RGB image read back: `(width, height, rgb8 rows)`.
pub fn read_rgb_png(path: &Path) -> Result<(u32, u32, Vec<u8>), ReidError> {
    let img = image::open(path).map_err(|e| ReidError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let rgb = img.to_rgb8();
    Ok((rgb.width(), rgb.height(), rgb.into_raw()))
}

/// A mask read back: `(width, height, ids)`.
pub fn read_mask_png(path: &Path) -> Result<(u32, u32, Vec<u32>), ReidError> {
    let img = image::open(path).map_err(|e| ReidError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let m = img.to_luma16();
    Ok((
        m.width(),
        m.height(),
        m.into_raw().into_iter().map(u32::from).collect(),
    ))
}
