//! Enums that are spelled in spec files and outputs: each variant's name is written once, in the
//! [`named!`](crate::named!) invocation beside the enum, and parsing, printing and "expected one
//! of" messages all derive from it.

/// An enum whose variants have fixed names in spec files and outputs.
pub trait Named: Sized + Copy + 'static {
    /// What a value of this enum is called in messages ("task", "friction model", ...).
    const KIND: &'static str;
    /// Every variant, in documentation order.
    const ALL: &'static [Self];

    /// The variant's name.
    fn name(self) -> &'static str;

    /// The variant called `name`, if any.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == name)
    }

    /// `"a", "b" or "c"`: the names for an error message.
    fn expected() -> String {
        let names: Vec<String> = Self::ALL
            .iter()
            .map(|v| format!("{:?}", v.name()))
            .collect();
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
            _ => names.join(""),
        }
    }
}

/// Implements [`Named`] for an enum: `named!(Friction, "friction model", { Florian => "florian",
/// Barto => "barto" });`.
#[macro_export]
macro_rules! named {
    ($ty:ty, $kind:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $crate::named::Named for $ty {
            const KIND: &'static str = $kind;
            const ALL: &'static [Self] = &[$(<$ty>::$variant),+];
            fn name(self) -> &'static str {
                match self {
                    $(<$ty>::$variant => $name),+
                }
            }
        }
        impl ::std::fmt::Display for $ty {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str($crate::named::Named::name(*self))
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::Named;

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Colour {
        Red,
        Green,
        Blue,
    }
    crate::named!(Colour, "colour", { Red => "red", Green => "green", Blue => "blue" });

    #[test]
    fn names_round_trip_and_list_themselves() {
        for &c in Colour::ALL {
            assert_eq!(Colour::from_name(c.name()), Some(c));
        }
        assert_eq!(Colour::from_name("Red"), None);
        assert_eq!(Colour::expected(), "\"red\", \"green\" or \"blue\"");
        assert_eq!(Colour::Green.to_string(), "green");
    }
}
