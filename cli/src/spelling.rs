//! How this command line names a setting in a library message: the flag, with its value
//! after a space (`--rmax`, `--fast 0.05`). The library marks settings in its messages
//! ([`granpack::setting`]); every message the binary shows passes through [`spelled`] once,
//! on its way to the terminal or into a file.

use granpack::setting::{spell, Setting};

/// The flag that gives `setting`, followed by `value` when the message carries one.
pub fn flag(setting: Setting, value: Option<&str>) -> String {
    let name = setting.key().replace('_', "-");
    match value {
        Some(v) => format!("--{name} {v}"),
        None => format!("--{name}"),
    }
}

/// `text` with the library's setting marks written as this command line's flags.
pub fn spelled(text: impl std::fmt::Display) -> String {
    spell(&text.to_string(), flag)
}

/// `eprintln!` for everything the binary says on stderr: the settings a library message
/// names come out as flags.
macro_rules! say {
    ($($arg:tt)*) => {
        eprintln!("{}", $crate::spelling::spelled(format_args!($($arg)*)))
    };
}
pub(crate) use say;

#[cfg(test)]
mod tests {
    use super::*;

    /// Every flag a message can name is a flag this command line has (or a global one).
    #[test]
    fn every_setting_a_message_can_name_is_a_flag_of_some_command() {
        use clap::CommandFactory;
        let cli = crate::Cli::command();
        let mut longs = std::collections::BTreeSet::new();
        for sub in cli.get_subcommands() {
            for a in sub.get_arguments() {
                if let Some(l) = a.get_long() {
                    longs.insert(l.to_string());
                }
            }
        }
        for &s in Setting::ALL {
            let f = flag(s, None);
            assert!(longs.contains(&f[2..]), "{f} is no flag of granpack");
        }
    }
}
