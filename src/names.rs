//! The names users type for the library's modes (`--blend sclerp`, `shading="pbr"`): one
//! table per enum, read by the CLI's argument parser, its help, the Python binding and
//! their error messages, so each name is spelled in exactly one place.
//!
//! Every enum here implements [`Named`], [`std::fmt::Display`] (its name) and
//! [`std::str::FromStr`] (from its name, with an [`UnknownName`] error that lists the
//! names it accepts).

use std::fmt;

use crate::anim::{BlendMode, InterpMode, PlayMode};
use crate::raster::Shading;
use crate::skin::SkinningMethod;

/// A mode with user-facing names.
pub trait Named: Copy + Eq + Send + Sync + 'static {
    /// What the values are, for messages ("skinning method").
    const WHAT: &'static str;
    /// Every value with its name and a one-line description, in the order help lists them.
    const TABLE: &'static [(Self, &'static str, &'static str)];

    /// The value's name.
    #[must_use]
    fn name(self) -> &'static str {
        Self::TABLE
            .iter()
            .find(|(v, _, _)| *v == self)
            .map_or("?", |(_, name, _)| name)
    }

    /// The value named `name` (exact, lower case).
    ///
    /// # Errors
    /// [`UnknownName`] for any other text.
    fn from_name(name: &str) -> Result<Self, UnknownName> {
        Self::TABLE
            .iter()
            .find(|(_, n, _)| *n == name)
            .map(|(v, _, _)| *v)
            .ok_or_else(|| UnknownName {
                what: Self::WHAT,
                given: name.to_owned(),
                known: Self::TABLE.iter().map(|(_, n, _)| *n).collect(),
            })
    }
}

/// A name that no value of a [`Named`] mode has.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownName {
    /// What was being named ("skinning method").
    pub what: &'static str,
    /// The text given.
    pub given: String,
    /// The names accepted, in table order.
    pub known: Vec<&'static str>,
}

impl fmt::Display for UnknownName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "unknown {} {:?} (", self.what, self.given)?;
        for (i, name) in self.known.iter().enumerate() {
            let sep = match i {
                0 => "",
                _ if i + 1 == self.known.len() => " or ",
                _ => ", ",
            };
            write!(f, "{sep}{name}")?;
        }
        write!(f, ")")
    }
}

impl std::error::Error for UnknownName {}

macro_rules! named {
    ($ty:ty, $what:literal, [$(($value:expr, $name:literal, $help:literal)),+ $(,)?]) => {
        impl Named for $ty {
            const WHAT: &'static str = $what;
            const TABLE: &'static [(Self, &'static str, &'static str)] =
                &[$(($value, $name, $help)),+];
        }

        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl std::str::FromStr for $ty {
            type Err = UnknownName;
            fn from_str(s: &str) -> Result<Self, UnknownName> {
                Self::from_name(s)
            }
        }
    };
}

named!(
    BlendMode,
    "blend mode",
    [
        (
            BlendMode::Sclerp,
            "sclerp",
            "Screw-linear: the exact weighted screw average (ScLERP, DIB)"
        ),
        (
            BlendMode::Dlb,
            "dlb",
            "Dual-quaternion linear blending: faster, close to sclerp for nearby poses"
        ),
    ]
);

named!(
    InterpMode,
    "interpolation mode",
    [
        (InterpMode::Spec, "spec", "As the glTF specification says"),
        (
            InterpMode::Screw,
            "screw",
            "ScLERP of each node's rigid local transform between keyframes"
        ),
    ]
);

named!(
    PlayMode,
    "play mode",
    [
        (PlayMode::Clamp, "clamp", "Hold the ends"),
        (PlayMode::Loop, "loop", "Wrap around"),
        (PlayMode::PingPong, "pingpong", "Forward, then backward"),
    ]
);

named!(
    SkinningMethod,
    "skinning method",
    [
        (
            SkinningMethod::Dqs,
            "dqs",
            "Dual-quaternion skinning (two-phase for scale)"
        ),
        (SkinningMethod::Lbs, "lbs", "Linear blend skinning"),
    ]
);

named!(
    Shading,
    "shading model",
    [
        (Shading::Pbr, "pbr", "Metallic-roughness PBR"),
        (
            Shading::Lambert,
            "lambert",
            "Ambient plus two diffuse lights"
        ),
        (Shading::Unlit, "unlit", "Base colour only"),
        (Shading::Normals, "normals", "Normals as colours"),
    ]
);

#[cfg(test)]
mod tests {
    use super::*;

    /// Every value is in its table once, under a distinct lower-case name, and parses back.
    fn check_table<T: Named + fmt::Debug + std::str::FromStr<Err = UnknownName>>(all: &[T]) {
        assert_eq!(T::TABLE.len(), all.len(), "{}: one row per value", T::WHAT);
        for &v in all {
            let rows = T::TABLE.iter().filter(|(t, _, _)| *t == v).count();
            assert_eq!(rows, 1, "{}: {v:?} has {rows} rows", T::WHAT);
            let name = v.name();
            assert!(
                !name.is_empty() && name.bytes().all(|b| b.is_ascii_lowercase()),
                "{name:?}"
            );
            assert_eq!(name.parse::<T>(), Ok(v));
        }
        let err = "Nope".parse::<T>().unwrap_err();
        assert_eq!(err.known.len(), all.len());
        assert!(err
            .to_string()
            .starts_with(&format!("unknown {} \"Nope\" (", T::WHAT)));
    }

    /// Fails to compile when a mode gains a value, so its row (and the list below) is added.
    #[allow(dead_code)]
    fn exhaustive(b: BlendMode, i: InterpMode, p: PlayMode, m: SkinningMethod, s: Shading) {
        match b {
            BlendMode::Sclerp | BlendMode::Dlb => {}
        }
        match i {
            InterpMode::Spec | InterpMode::Screw => {}
        }
        match p {
            PlayMode::Clamp | PlayMode::Loop | PlayMode::PingPong => {}
        }
        match m {
            SkinningMethod::Dqs | SkinningMethod::Lbs => {}
        }
        match s {
            Shading::Pbr | Shading::Lambert | Shading::Unlit | Shading::Normals => {}
        }
    }

    #[test]
    fn every_mode_has_one_name_that_parses_back() {
        check_table(&[BlendMode::Sclerp, BlendMode::Dlb]);
        check_table(&[InterpMode::Spec, InterpMode::Screw]);
        check_table(&[PlayMode::Clamp, PlayMode::Loop, PlayMode::PingPong]);
        check_table(&[SkinningMethod::Dqs, SkinningMethod::Lbs]);
        check_table(&[
            Shading::Pbr,
            Shading::Lambert,
            Shading::Unlit,
            Shading::Normals,
        ]);
    }

    #[test]
    fn an_unknown_name_lists_the_known_ones() {
        let err = "phong".parse::<Shading>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown shading model \"phong\" (pbr, lambert, unlit or normals)"
        );
        let err = "x".parse::<SkinningMethod>().unwrap_err();
        assert_eq!(
            err.to_string(),
            "unknown skinning method \"x\" (dqs or lbs)"
        );
    }
}
