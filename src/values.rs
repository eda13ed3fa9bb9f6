//! The closed sets of the command line as clap [`ValueEnum`](clap::ValueEnum)s, so `--help`
//! lists their values and a wrong one is refused with the list. Each mirrors a library enum
//! variant for variant and converts both ways (so a variant added to the library and not here
//! fails to compile); the names clap derives (kebab-case) are the library's `name()`s, which a
//! test checks.

macro_rules! value_enum {
    ($(#[$doc:meta])* $arg:ident => $target:ty { $($(#[$vdoc:meta])* $v:ident),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
        pub enum $arg {
            $($(#[$vdoc])* $v),+
        }

        impl From<$arg> for $target {
            fn from(a: $arg) -> Self {
                match a {
                    $($arg::$v => <$target>::$v),+
                }
            }
        }

        impl From<$target> for $arg {
            fn from(t: $target) -> Self {
                match t {
                    $(<$target>::$v => $arg::$v),+
                }
            }
        }
    };
}

value_enum! {
    /// A split of the generated world (`ieve_scenes::Split`).
    SplitArg => ieve_scenes::Split {
        /// 3 small houses, committed (CI).
        Smoke,
        /// 145 houses.
        Train,
        /// 36 houses.
        Val,
        /// 35 houses.
        Test,
    }
}

value_enum! {
    /// A named head camera (`ieve_sim::render::CameraPreset`).
    CameraArg => ieve_sim::render::CameraPreset {
        /// Habitat's IIN challenge: 480 × 640, hfov 42°, depth 0.5–5 m (the default).
        IinChallenge,
        /// The IEVE release as run: 480 × 640, hfov 79°, depth 0–30 m.
        IeveRelease,
    }
}

value_enum! {
    /// A named body (`ieve_sim::physics::EmbodimentPreset`).
    EmbodimentArg => ieve_sim::physics::EmbodimentPreset {
        /// Stretch as the paper and the IIN challenge model it: 1.41 m × 0.17 m (the default).
        Stretch,
        /// The IEVE release's body: Stretch's height with a 0.10 m radius.
        IeveRelease,
    }
}

value_enum! {
    /// The IEVE agent's perception (`ieve_agent::PerceptionKind`).
    PerceptionArg => ieve_agent::PerceptionKind {
        /// Ground-truth instances of every category.
        Oracle,
        /// Ground-truth semantic segmentation of the goal categories.
        GtSemantic,
        /// Ground truth with misses, chair/couch confusions and false positives.
        NoisySemantic,
        /// An ONNX instance-segmentation model on colour (needs --seg-model and --class-map).
        Onnx,
    }
}

value_enum! {
    /// The IEVE agent's switch policy (`ieve_agent::SwitchKind`).
    SwitchArg => ieve_agent::SwitchKind {
        /// Exploration–verification–exploitation (the paper's).
        Eve,
        /// Exploration–exploitation: one fixed threshold, no verification.
        Ee,
    }
}

value_enum! {
    /// How the IEVE agent explores (`ieve_agent::ExploreKind`).
    ExploreArg => ieve_agent::ExploreKind {
        /// The nearest frontier of the unexplored area.
        Frontier,
        /// A random map cell, renewed now and then.
        Random,
        /// The learned global policy (ONNX; `--explore-policy`).
        Rl,
    }
}

value_enum! {
    /// A feature matcher (`ieve_agent::matching::MatcherKind`).
    MatcherArg => ieve_agent::matching::MatcherKind {
        /// DISK + LightGlue: the paper's matcher.
        DiskLightglue,
        /// XFeat + LighterGlue: a matcher designed for CPUs.
        XfeatLighterglue,
    }
}

value_enum! {
    /// The matcher's inference runtime (`ieve_agent::matching::Runtime`).
    RuntimeArg => ieve_agent::matching::Runtime {
        /// ONNX Runtime, CPU (f32).
        Onnxruntime,
        /// ONNX Runtime's CUDA provider, GPU 0 (f32; needs ./scripts/setup-gpu.sh).
        OnnxruntimeCuda,
        /// OpenVINO, CPU (f32, or bf16 on AMX).
        Openvino,
    }
}

value_enum! {
    /// The matcher's arithmetic precision (`ieve_agent::matching::Precision`).
    PrecisionArg => ieve_agent::matching::Precision {
        /// 32-bit floats.
        F32,
        /// bfloat16 products with f32 accumulation (OpenVINO; fast on AMX).
        Bf16,
    }
}

value_enum! {
    /// Which ω a calibration reads (`ieve_reid::calibrate::Omega`).
    OmegaArg => ieve_reid::calibrate::Omega {
        /// Whole goal image against the whole view (the release).
        Whole,
        /// Whole-image matches whose view keypoint lies on the candidate's mask.
        InMask,
        /// The view's keypoints restricted to the candidate's box before matching.
        Box,
    }
}

#[cfg(test)]
mod tests {
    use clap::ValueEnum;

    use super::*;

    /// Every value's command-line name is the library's name of the value it converts to.
    fn same_names<A: ValueEnum + Copy, T: From<A>>(name: fn(T) -> &'static str) {
        for a in A::value_variants() {
            let shown = a.to_possible_value().map(|p| p.get_name().to_string());
            assert_eq!(shown.as_deref(), Some(name(T::from(*a))));
        }
    }

    #[test]
    fn command_line_names_are_the_libraries_names() {
        same_names::<SplitArg, ieve_scenes::Split>(ieve_scenes::Split::name);
        same_names::<CameraArg, ieve_sim::render::CameraPreset>(
            ieve_sim::render::CameraPreset::name,
        );
        same_names::<EmbodimentArg, ieve_sim::physics::EmbodimentPreset>(
            ieve_sim::physics::EmbodimentPreset::name,
        );
        same_names::<PerceptionArg, ieve_agent::PerceptionKind>(ieve_agent::PerceptionKind::name);
        same_names::<SwitchArg, ieve_agent::SwitchKind>(ieve_agent::SwitchKind::name);
        same_names::<ExploreArg, ieve_agent::ExploreKind>(ieve_agent::ExploreKind::name);
        same_names::<MatcherArg, ieve_agent::matching::MatcherKind>(
            ieve_agent::matching::MatcherKind::name,
        );
        same_names::<OmegaArg, ieve_reid::calibrate::Omega>(ieve_reid::calibrate::Omega::name);
        same_names::<RuntimeArg, ieve_agent::matching::Runtime>(
            ieve_agent::matching::Runtime::name,
        );
        same_names::<PrecisionArg, ieve_agent::matching::Precision>(
            ieve_agent::matching::Precision::name,
        );
    }
}
