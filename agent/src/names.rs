//! `kebab_names!`: the `name` / `Display` / `FromStr` triple of a kebab-case enum, so that its
//! command-line spelling and its serde spelling (`rename_all = "kebab-case"`) stay one list.
//! A leaf module: the enums live in [`crate::config`] and [`crate::perception`], which both
//! take the macro from here (and so not from each other).

/// `kebab_names!(Kind { Variant => "variant", ... })` implements `Kind::name`, `Display` (the
/// name) and `FromStr` (the name back; an unknown name is an error listing the known ones).
macro_rules! kebab_names {
    ($t:ty { $($v:ident => $n:literal),+ $(,)? }) => {
        impl $t {
            pub fn name(self) -> &'static str {
                match self { $(<$t>::$v => $n),+ }
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }
        impl std::str::FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                match s {
                    $($n => Ok(<$t>::$v),)+
                    _ => Err(format!(
                        "unknown {} {s:?} (expected one of: {})",
                        stringify!($t),
                        [$($n),+].join(", ")
                    )),
                }
            }
        }
    };
}
pub(crate) use kebab_names;
