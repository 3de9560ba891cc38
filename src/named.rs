//! Closed sets of named choices (a contact model, a sweep precision, an export engine): each
//! is declared once with [`named_choices!`], which gives it its list, its one spelling, its one
//! parser and the string conversions serde uses, so that a scene file, a flag and a Python
//! keyword accept and print the same names.

/// Declares `ALL`, `name()`, `FromStr` (an unknown name is refused with the list of known
/// ones), `Display`, `TryFrom<String>` and `From<Self> for String` for a fieldless enum:
/// `named_choices!(Engine, "engine", [Lammps => "lammps", Liggghts => "liggghts"]);`
macro_rules! named_choices {
    ($ty:ident, $what:literal, [$($variant:ident => $name:literal),+ $(,)?]) => {
        impl $ty {
            /// Every choice, in the order of its declaration.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The choice's one spelling, in files, flags and keywords.
            pub fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                let t = s.trim();
                $ty::ALL.iter().copied().find(|c| c.name() == t).ok_or_else(|| {
                    let names: Vec<&str> = $ty::ALL.iter().map(|c| c.name()).collect();
                    format!("unknown {} `{t}`: expected {}", $what, names.join(", "))
                })
            }
        }

        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl TryFrom<String> for $ty {
            type Error = String;
            fn try_from(s: String) -> Result<Self, String> {
                s.parse()
            }
        }

        impl From<$ty> for String {
            fn from(c: $ty) -> String {
                c.name().to_string()
            }
        }
    };
}
pub(crate) use named_choices;

#[cfg(test)]
mod tests {
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Fruit {
        Apple,
        BloodOrange,
    }
    super::named_choices!(Fruit, "fruit", [Apple => "apple", BloodOrange => "blood-orange"]);

    #[test]
    fn names_parse_print_and_list_the_choices_when_unknown() {
        assert_eq!(" blood-orange ".parse::<Fruit>(), Ok(Fruit::BloodOrange));
        assert_eq!(Fruit::Apple.to_string(), "apple");
        assert_eq!(String::from(Fruit::BloodOrange), "blood-orange");
        assert_eq!(
            "pear".parse::<Fruit>().unwrap_err(),
            "unknown fruit `pear`: expected apple, blood-orange"
        );
        assert_eq!(Fruit::ALL, [Fruit::Apple, Fruit::BloodOrange]);
    }
}
