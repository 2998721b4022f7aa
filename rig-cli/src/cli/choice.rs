//! clap adapters for the library's plain enums. The library derives nothing from clap (it does not
//! depend on it); here each enum the command line offers gets its names and one-line help.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use rig::devices::UpAxis;
use rig::link::loadstar::LoadUnit;

/// A library enum offered on the command line as a closed set of values.
pub trait Choice: Copy + Send + Sync + 'static {
    /// Every value, in the order `--help` lists them.
    const ALL: &'static [Self];
    /// The command-line name and its one-line help.
    fn describe(self) -> (&'static str, &'static str);
}

/// The value parser of a [`Choice`]: its names (with their help) are the possible values.
pub fn parser<T: Choice>() -> impl TypedValueParser<Value = T> {
    let values = T::ALL.iter().map(|v| {
        let (name, help) = v.describe();
        PossibleValue::new(name).help(help)
    });
    PossibleValuesParser::new(values).try_map(|name| {
        T::ALL
            .iter()
            .copied()
            .find(|v| v.describe().0 == name)
            .ok_or("not one of the possible values")
    })
}

impl Choice for UpAxis {
    const ALL: &'static [Self] = &[UpAxis::Y, UpAxis::Z];

    fn describe(self) -> (&'static str, &'static str) {
        match self {
            UpAxis::Y => (
                "y",
                "y up: Motive's default (right-handed x, y-up, z); stream (x, y, z) = world (x, z, −y)",
            ),
            UpAxis::Z => (
                "z",
                "z up: as the rig's world frame (Motive's \"Up Axis\" streaming setting = Z)",
            ),
        }
    }
}

impl Choice for LoadUnit {
    const ALL: &'static [Self] = &[LoadUnit::Lb, LoadUnit::Kg, LoadUnit::N];

    fn describe(self) -> (&'static str, &'static str) {
        match self {
            LoadUnit::Lb => ("lb", "Pound-force (the interface's factory default)"),
            LoadUnit::Kg => ("kg", "Kilogram-force"),
            LoadUnit::N => ("n", "Newton"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse<T: Choice>(name: &str) -> Result<T, clap::Error> {
        let command = clap::Command::new("test");
        parser::<T>().parse_ref(&command, None, std::ffi::OsStr::new(name))
    }

    #[test]
    fn every_name_parses_to_its_value_and_others_are_refused() {
        for &axis in UpAxis::ALL {
            assert_eq!(parse::<UpAxis>(axis.describe().0).unwrap(), axis);
        }
        for &unit in LoadUnit::ALL {
            assert_eq!(parse::<LoadUnit>(unit.describe().0).unwrap(), unit);
        }
        assert!(parse::<UpAxis>("x").is_err());
        assert!(parse::<LoadUnit>("N").is_err());
    }
}
