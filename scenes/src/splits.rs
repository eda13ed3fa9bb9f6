//! Dataset splits of generated houses: disjoint seed ranges sized like HM3D-SEM's, and writing a
//! split's houses to disk (`<name>.glb`, `<name>.annotation.json`, `<name>.floorplan.png`).

use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError, write_atomic};
use crate::house::{self, HouseSpec};

/// A split of the generated world.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// 3 small houses committed for CI.
    Smoke,
    Train,
    Val,
    Test,
}

impl Split {
    pub const ALL: [Split; 4] = [Split::Smoke, Split::Train, Split::Val, Split::Test];

    pub fn name(self) -> &'static str {
        match self {
            Split::Smoke => "smoke",
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    /// Number of houses (HM3D-SEM: 145 train, 36 val, 35 test).
    pub fn house_count(self) -> u32 {
        match self {
            Split::Smoke => 3,
            Split::Train => 145,
            Split::Val => 36,
            Split::Test => 35,
        }
    }

    /// First seed of the split; splits use disjoint ranges.
    pub fn first_seed(self) -> u64 {
        match self {
            Split::Smoke => 100,
            Split::Train => 10_000,
            Split::Val => 20_000,
            Split::Test => 30_000,
        }
    }

    pub fn spec(self) -> HouseSpec {
        match self {
            Split::Smoke => HouseSpec::smoke(),
            _ => HouseSpec::standard(),
        }
    }

    /// Name of the `index`-th house, e.g. `val-007`.
    pub fn house_name(self, index: u32) -> String {
        format!("{}-{index:03}", self.name())
    }

    pub fn seed(self, index: u32) -> u64 {
        self.first_seed() + index as u64
    }
}

impl FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Split::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| format!("unknown split {s:?} (expected smoke, train, val or test)"))
    }
}

/// What one written house looks like on disk.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WrittenHouse {
    pub name: String,
    pub seed: u64,
    pub glb: PathBuf,
    pub annotation: PathBuf,
    pub floor_plan: PathBuf,
    pub glb_bytes: usize,
    pub triangles: usize,
    pub rooms: usize,
    pub instances: usize,
}

/// Generates one house and writes its three files into `dir` (atomically, file by file).
pub fn write_house(dir: &Path, name: &str, seed: u64, spec: &HouseSpec) -> Result<WrittenHouse> {
    spec.validate()
        .map_err(|m| SceneError::invalid(dir, format!("house spec: {m}")))?;
    let house = house::generate(name, seed, spec);
    let textures = crate::gltf_io::render_textures(&house);
    let glb = crate::gltf_io::write_glb(&house, &textures);
    let annotation = serde_json::to_vec_pretty(&house.annotation).expect("annotation serialises");
    let glb_path = dir.join(format!("{name}.glb"));
    let ann_path = dir.join(format!("{name}.annotation.json"));
    let plan_path = dir.join(format!("{name}.floorplan.png"));
    write_atomic(&glb_path, &glb)?;
    write_atomic(&ann_path, &annotation)?;
    let plan = crate::floorplan::floor_plan(&house.annotation);
    ieve_io::png::write(
        &plan_path,
        plan.width(),
        plan.height(),
        ieve_io::png::Pixels::Rgb8(plan.as_raw()),
    )?;
    let triangles = house
        .rooms
        .iter()
        .flat_map(|r| {
            r.structure
                .iter()
                .chain(r.objects.iter().flat_map(|o| o.primitives.iter()))
        })
        .map(|p| p.mesh.indices.len() / 3)
        .sum();
    Ok(WrittenHouse {
        name: name.to_string(),
        seed,
        glb: glb_path,
        annotation: ann_path,
        floor_plan: plan_path,
        glb_bytes: glb.len(),
        triangles,
        rooms: house.annotation.rooms.len(),
        instances: house.annotation.instances.len(),
    })
}
