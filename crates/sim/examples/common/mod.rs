//! Argument handling shared by the examples: `FILE [positional …] [key=value …]`.

#![allow(dead_code, reason = "each example uses only some of it")]

use antislip_sim::Scenario;

/// The command line after the program name: the scenario file (default
/// `scenarios/paper-straight.toml`), then the example's own positional
/// arguments, then `key=value` overrides.
pub struct Args {
    /// The scenario file.
    pub file: String,
    /// The arguments that are not `key=value`, in order.
    pub positional: Vec<String>,
    /// The `key=value` overrides, in order.
    pub overrides: Vec<(String, String)>,
}

impl Args {
    /// Reads `std::env::args()`.
    pub fn from_env() -> Self {
        let mut args = std::env::args().skip(1);
        let file = args
            .next()
            .unwrap_or_else(|| "scenarios/paper-straight.toml".into());
        let (mut positional, mut overrides) = (Vec::new(), Vec::new());
        for a in args {
            match a.split_once('=') {
                Some((k, v)) => overrides.push((k.to_owned(), v.to_owned())),
                None => positional.push(a),
            }
        }
        Self {
            file,
            positional,
            overrides,
        }
    }

    /// Positional argument `i` parsed, or `default` when absent or not a number.
    pub fn number<N: std::str::FromStr>(&self, i: usize, default: N) -> N {
        self.positional
            .get(i)
            .and_then(|s| s.parse().ok())
            .unwrap_or(default)
    }

    /// The scenario with the overrides; prints the error and exits with 1.
    pub fn scenario(&self) -> Scenario {
        let overrides: Vec<antislip_sim::Override> = self
            .overrides
            .iter()
            .map(|(k, v)| {
                antislip_sim::Override::from_key_value(k, v, format!("{k}={v}")).unwrap_or_else(
                    |e| {
                        eprintln!("{e}");
                        std::process::exit(1)
                    },
                )
            })
            .collect();
        Scenario::from_file_with_overrides(&self.file, &overrides).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(1)
        })
    }
}
