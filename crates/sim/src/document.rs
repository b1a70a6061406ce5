//! The scenario document: a TOML table, the dotted key paths that address
//! its values (with array indices: `track.surface[1].preset`), overrides of
//! them (the CLI's `--set`, Python's `with_changes`, a sweep's axes), and
//! where a key path stands in the file's text.

use std::fmt;
use std::str::FromStr;

/// One step of a [`KeyPath`]: a key of a table, or an index into an array.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum KeySegment {
    /// A key (it may hold dots: a sweep's `axes."controller.kind"`).
    Key(String),
    /// An index into an array (0-based).
    Index(usize),
}

/// A path into a TOML document: keys and array indices, as scenario errors,
/// `--set`, Python's `with_changes`, sweep axes and the places of sweep and
/// programme errors write it: `controller.period_s`,
/// `track.surface[1].preset`, `axes."controller.kind"[1]` (a key that is not
/// bare is quoted, as TOML writes it).
///
/// ```
/// use antislip_sim::{KeyPath, KeySegment};
///
/// let path: KeyPath = "track.surface[1].preset".parse()?;
/// assert_eq!(path.segments().len(), 4);
/// assert_eq!(path.segments()[2], KeySegment::Index(1));
/// assert_eq!(path.to_string(), "track.surface[1].preset");
/// assert!("track..preset".parse::<KeyPath>().is_err());
/// let place = KeyPath::root().key("axes").key("controller.kind").index(1);
/// assert_eq!(place.to_string(), "axes.\"controller.kind\"[1]");
/// # Ok::<(), String>(())
/// ```
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct KeyPath(Vec<KeySegment>);

impl KeyPath {
    /// The empty path: the document itself.
    pub fn root() -> Self {
        Self(Vec::new())
    }

    /// This path, then the key `name`.
    #[must_use]
    pub fn key(mut self, name: &str) -> Self {
        self.0.push(KeySegment::Key(name.to_owned()));
        self
    }

    /// This path, then the index `i`.
    #[must_use]
    pub fn index(mut self, i: usize) -> Self {
        self.0.push(KeySegment::Index(i));
        self
    }

    /// Adds the key `name` at the end.
    pub fn push_key(&mut self, name: &str) {
        self.0.push(KeySegment::Key(name.to_owned()));
    }

    /// Adds the index `i` at the end.
    pub fn push_index(&mut self, i: usize) {
        self.0.push(KeySegment::Index(i));
    }

    /// This path, then `rest`'s steps.
    #[must_use]
    pub fn join(mut self, rest: &[KeySegment]) -> Self {
        self.0.extend_from_slice(rest);
        self
    }

    /// The steps, outermost first.
    pub fn segments(&self) -> &[KeySegment] {
        &self.0
    }

    /// Whether the path is empty (the document itself).
    pub fn is_root(&self) -> bool {
        self.0.is_empty()
    }

    /// Whether `self` is `other` or lies inside it (`controller.smc.gamma1_per_s`
    /// lies inside `controller`, `track.surface[1].preset` inside
    /// `track.surface`).
    pub fn starts_with(&self, other: &KeyPath) -> bool {
        self.0.starts_with(&other.0)
    }

    /// The key and index pairs of a scenario path (`track.surface[1]` is
    /// one pair), or `None` when an index follows no key.
    fn pairs(&self) -> Option<Vec<(&str, Option<usize>)>> {
        let mut pairs: Vec<(&str, Option<usize>)> = Vec::new();
        for segment in &self.0 {
            match segment {
                KeySegment::Key(name) => pairs.push((name, None)),
                KeySegment::Index(i) => match pairs.last_mut() {
                    Some((_, index @ None)) => *index = Some(*i),
                    _ => return None,
                },
            }
        }
        Some(pairs)
    }
}

impl FromStr for KeyPath {
    type Err = String;

    /// A dotted key with optional indices (`track.surface[1].preset`); keys
    /// are written bare.
    fn from_str(key: &str) -> Result<Self, Self::Err> {
        if key.trim().is_empty() {
            return Err("the key is empty: write a dotted key such as controller.kind".into());
        }
        let mut segments = Vec::new();
        for part in key.split('.') {
            let (name, index) = match part.split_once('[') {
                Some((name, rest)) => {
                    let index = rest
                        .strip_suffix(']')
                        .and_then(|i| i.parse::<usize>().ok())
                        .ok_or_else(|| format!("`{part}` in `{key}`: write an index as name[0]"))?;
                    (name, Some(index))
                }
                None => (part, None),
            };
            if name.is_empty() {
                return Err(format!("`{key}` has an empty key segment"));
            }
            segments.push(KeySegment::Key(name.to_owned()));
            segments.extend(index.map(KeySegment::Index));
        }
        Ok(Self(segments))
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                KeySegment::Key(k) => {
                    if i > 0 {
                        f.write_str(".")?;
                    }
                    let bare = !k.is_empty()
                        && k.chars()
                            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                    if bare {
                        f.write_str(k)?;
                    } else {
                        write!(f, "{k:?}")?;
                    }
                }
                KeySegment::Index(index) => write!(f, "[{index}]")?,
            }
        }
        Ok(())
    }
}

/// One change of a scenario document: a key path and its new value, or
/// `None` to remove the key (back to its default).
///
/// `label` names the change in error messages, as the user wrote it
/// (`--set wheelset.mass_kg=-1`), so an error in an override never points at
/// a line of the file that does not hold it.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// Where.
    pub key: KeyPath,
    /// The new value; `None` removes the key.
    pub value: Option<toml::Value>,
    /// How the user wrote it, for error messages.
    pub label: String,
}

impl Override {
    /// A change from the command line's `KEY=VALUE`: the value is read as a
    /// TOML value (`1e-3`, `true`, `"ice"`, `[1, 2]`, `{ c1 = 1.0 }`), or
    /// taken as a bare string when it is not one (`controller.kind=smc`).
    ///
    /// # Errors
    /// A message naming the argument when it is not `KEY=VALUE` or the key
    /// is not a valid key path.
    ///
    /// ```
    /// use antislip_sim::Override;
    ///
    /// let o = Override::from_cli("track.surface[1].preset=ice")?;
    /// assert_eq!(o.value, Some(toml::Value::String("ice".into())));
    /// assert_eq!(o.label, "--set track.surface[1].preset=ice");
    /// let n = Override::from_cli("controller.period_s=1e-3")?;
    /// assert_eq!(n.value, Some(toml::Value::Float(1e-3)));
    /// # Ok::<(), String>(())
    /// ```
    pub fn from_cli(argument: &str) -> Result<Self, String> {
        let (key, value) = argument.split_once('=').ok_or_else(|| {
            format!("`{argument}` is not KEY=VALUE (for example controller.kind=smc)")
        })?;
        Self::from_key_value(key.trim(), value.trim(), format!("--set {argument}"))
    }

    /// A change from a key and a value in TOML syntax (or a bare string),
    /// named `label` in errors.
    ///
    /// # Errors
    /// A message naming the key when it is not a valid key path.
    pub fn from_key_value(key: &str, value: &str, label: String) -> Result<Self, String> {
        let key: KeyPath = key.parse()?;
        let value = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_owned()));
        Ok(Self {
            key,
            value: Some(value),
            label,
        })
    }
}

/// Sets (or, for `None`, removes) the value at `path` in `doc`. Missing
/// tables on the way are created; an index one past the end of an array of
/// tables appends a table to it.
///
/// # Errors
/// What is in the way, naming the segment (`controller` is not a table,
/// `track.surface` has 3 entries, …).
pub fn set(
    doc: &mut toml::Table,
    path: &KeyPath,
    value: Option<toml::Value>,
) -> Result<(), String> {
    let pairs = path
        .pairs()
        .ok_or_else(|| format!("`{path}`: an index follows no key"))?;
    let mut table = doc;
    for (n, &(name, index)) in pairs.iter().enumerate() {
        let last = n + 1 == pairs.len();
        match index {
            None if last => {
                match value {
                    Some(v) => table.insert(name.to_owned(), v),
                    None => table.remove(name),
                };
                return Ok(());
            }
            None => {
                let entry = table
                    .entry(name.to_owned())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                let kind = entry.type_str();
                table = entry
                    .as_table_mut()
                    .ok_or_else(|| format!("`{name}` is {kind}, not a table"))?;
            }
            Some(i) => {
                let entry = table
                    .entry(name.to_owned())
                    .or_insert_with(|| toml::Value::Array(Vec::new()));
                let kind = entry.type_str();
                let array = entry
                    .as_array_mut()
                    .ok_or_else(|| format!("`{name}` is {kind}, not an array of tables"))?;
                if i == array.len() && value.is_some() {
                    array.push(toml::Value::Table(toml::Table::new()));
                }
                let len = array.len();
                if i >= len {
                    return Err(format!(
                        "`{name}` has {len} entries: index {i} is out of range (0..{len}; {len} appends one)"
                    ));
                }
                if last {
                    match value {
                        Some(v) => array[i] = v,
                        None => {
                            array.remove(i);
                        }
                    }
                    return Ok(());
                }
                let kind = array[i].type_str();
                table = array[i]
                    .as_table_mut()
                    .ok_or_else(|| format!("`{name}[{i}]` is {kind}, not a table"))?;
            }
        }
    }
    Ok(())
}

/// The value at `path` in `doc`, if there is one.
pub fn get<'a>(doc: &'a toml::Table, path: &KeyPath) -> Option<&'a toml::Value> {
    let mut segments = path.segments().iter();
    let mut value = match segments.next()? {
        KeySegment::Key(k) => doc.get(k)?,
        KeySegment::Index(_) => return None,
    };
    for segment in segments {
        value = match segment {
            KeySegment::Key(k) => value.as_table()?.get(k)?,
            KeySegment::Index(i) => value.as_array()?.get(*i)?,
        };
    }
    Some(value)
}

/// 1-based (line, column) of byte `offset` in `text` (the column counts
/// characters).
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Where the keys of a TOML text stand: the one locator of scenario,
/// sweep and programme errors (`file:line:column`). The text is parsed
/// once, with its spans, when the locator is made (a sweep locates every
/// axis value's label: parsing the text for each made a long axis
/// quadratic, 13 s for 10001 values).
///
/// ```
/// use antislip_sim::{KeyPath, Locator};
///
/// let text = "seed = 1\n\n[controller]\nkind = \"smc\"\n";
/// let at = Locator::new(text);
/// assert_eq!(at.locate(&"controller.kind".parse()?), Some((4, 1)));
/// // A key the text leaves out points at its table.
/// assert_eq!(at.locate(&"controller.period_s".parse()?), Some((3, 2)));
/// assert_eq!(at.locate(&KeyPath::root().key("nothing")), None);
/// # Ok::<(), String>(())
/// ```
#[derive(Debug)]
pub struct Locator<'a> {
    text: &'a str,
    parsed: Option<toml::de::DeValue<'a>>,
}

impl<'a> Locator<'a> {
    /// A locator of the keys of `text` (a TOML document; one that is not
    /// TOML locates nothing).
    pub fn new(text: &'a str) -> Self {
        use toml::de::{DeTable, DeValue};
        Self {
            text,
            parsed: DeTable::parse(text)
                .ok()
                .map(|doc| DeValue::Table(doc.into_inner())),
        }
    }

    /// The text.
    pub fn text(&self) -> &'a str {
        self.text
    }

    /// 1-based (line, column) of the key of `path` in the text: of its
    /// deepest part that the text holds (a key left out of the file points
    /// at its table; an index, at the array's item); `None` when the text
    /// holds none of it (or is not TOML).
    pub fn locate(&self, path: &KeyPath) -> Option<(usize, usize)> {
        use toml::de::DeValue;
        let mut current = self.parsed.as_ref()?;
        let mut span = None;
        for segment in path.segments() {
            match (segment, current) {
                (KeySegment::Key(k), DeValue::Table(t)) => {
                    let Some((key, value)) = t.get_key_value(k.as_str()) else {
                        break;
                    };
                    span = Some(key.span());
                    current = value.get_ref();
                }
                (KeySegment::Index(i), DeValue::Array(items)) => {
                    let Some(item) = items.get(*i) else { break };
                    span = Some(item.span());
                    current = item.get_ref();
                }
                _ => break,
            }
        }
        span.map(|s| line_column(self.text, s.start))
    }
}

/// Keys that were renamed so every quantity's key carries its SI unit (and
/// keys that moved): the old dotted path (`[]` for any index) and the new
/// one. A file that uses an old name is refused with a message naming the
/// new one.
pub(crate) const RENAMED: &[(&str, &str)] = &[
    ("estimator.period", "estimator.period_s"),
    (
        "estimator.excitation_window",
        "estimator.excitation_window_s",
    ),
    ("estimator.min_slip_spread", "estimator.min_slip_spread_m_s"),
    (
        "estimator.measurement.period",
        "estimator.measurement.period_s",
    ),
    (
        "estimator.measurement.cutoff_frequency",
        "estimator.measurement.cutoff_frequency_hz",
    ),
    (
        "estimator.measurement.mass",
        "estimator.measurement.mass_kg",
    ),
    (
        "estimator.measurement.inertia",
        "estimator.measurement.inertia_kg_m2",
    ),
    (
        "estimator.measurement.radius",
        "estimator.measurement.radius_m",
    ),
    (
        "estimator.measurement.gravity",
        "estimator.measurement.gravity_m_s2",
    ),
    ("estimator.rls.slip_range", "estimator.rls.slip_range_m_s"),
    (
        "estimator.rls.bank.rate_range",
        "estimator.rls.bank.rate_range_s_per_m",
    ),
    (
        "estimator.rls.projection.rate_range",
        "estimator.rls.projection.rate_range_s_per_m",
    ),
    ("estimator.searcher.bounds", "estimator.searcher.bounds_m_s"),
    (
        "estimator.searcher.tolerance",
        "estimator.searcher.tolerance_m_s",
    ),
    (
        "estimator.searcher.spread_tolerance",
        "estimator.searcher.spread_tolerance_m_s",
    ),
    (
        "estimator.searcher.warm_spread",
        "estimator.searcher.warm_spread_m_s",
    ),
    ("controller.period", "controller.period_s"),
    ("controller.torque_max", "controller.torque_max_n_m"),
    (
        "controller.failsafe_release_time",
        "controller.failsafe_release_time_s",
    ),
    (
        "controller.fallback_hold_time",
        "controller.fallback_hold_time_s",
    ),
    ("controller.plant.mass", "controller.plant.mass_kg"),
    ("controller.plant.inertia", "controller.plant.inertia_kg_m2"),
    ("controller.plant.radius", "controller.plant.radius_m"),
    ("controller.smc.gamma1", "controller.smc.gamma1_per_s"),
    ("controller.smc.gamma2", "controller.smc.gamma2_m_s2"),
    ("controller.stsmc.k1", "controller.stsmc.k1_sqrt_m_per_s"),
    ("controller.stsmc.k2", "controller.stsmc.k2_m_s3"),
    (
        "controller.rule_based.release_slip_velocity",
        "controller.rule_based.release_slip_velocity_m_s",
    ),
    (
        "controller.rule_based.reapply_slip_velocity",
        "controller.rule_based.reapply_slip_velocity_m_s",
    ),
    (
        "controller.rule_based.release_deceleration",
        "controller.rule_based.release_deceleration_m_s2",
    ),
    (
        "controller.rule_based.recovery_acceleration",
        "controller.rule_based.recovery_acceleration_m_s2",
    ),
    (
        "controller.rule_based.release_time",
        "controller.rule_based.release_time_s",
    ),
    (
        "controller.rule_based.reapply_time",
        "controller.rule_based.reapply_time_s",
    ),
    (
        "controller.rule_based.deceleration_filter_time",
        "controller.rule_based.deceleration_filter_time_s",
    ),
    (
        "controller.rule_based.min_speed",
        "controller.low_speed.cut_out_speed_m_s",
    ),
    (
        "track.surface[].double_exponential.a",
        "track.surface[].double_exponential.a_s_per_m",
    ),
    (
        "track.surface[].double_exponential.b",
        "track.surface[].double_exponential.b_s_per_m",
    ),
    (
        "track.surface[].polach.decay",
        "track.surface[].polach.decay_s_per_m",
    ),
    (
        "track.surface[].transition",
        "track.surface[].transition_s (a time-started surface) or transition_m (a position-started one)",
    ),
];

/// The first renamed key that `doc` still uses: its path as written
/// (with indices) and the new name.
pub(crate) fn find_renamed(doc: &toml::Table) -> Option<(String, &'static str)> {
    fn walk(
        table: &toml::Table,
        written: &KeyPath,
        pattern: &str,
    ) -> Option<(String, &'static str)> {
        for (key, value) in table {
            let written = written.clone().key(key);
            let pattern = if pattern.is_empty() {
                key.clone()
            } else {
                format!("{pattern}.{key}")
            };
            if let Some((_, new)) = RENAMED.iter().find(|(old, _)| *old == pattern) {
                return Some((written.to_string(), new));
            }
            match value {
                toml::Value::Table(t) => {
                    if let Some(found) = walk(t, &written, &pattern) {
                        return Some(found);
                    }
                }
                toml::Value::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        if let toml::Value::Table(t) = item
                            && let Some(found) =
                                walk(t, &written.clone().index(i), &format!("{pattern}[]"))
                        {
                            return Some(found);
                        }
                    }
                }
                _ => {}
            }
        }
        None
    }
    walk(doc, &KeyPath::root(), "")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(s: &str) -> KeyPath {
        s.parse().expect("valid path")
    }

    #[test]
    fn set_get_and_remove_through_tables_and_arrays() {
        let mut doc: toml::Table = toml::from_str(
            "[[track.surface]]\nstart_s = 0.0\npreset = \"dry\"\n[[track.surface]]\nstart_s = 2.0\npreset = \"wet\"\n",
        )
        .expect("toml");
        set(
            &mut doc,
            &path("track.surface[1].preset"),
            Some("ice".into()),
        )
        .expect("set");
        assert_eq!(
            get(&doc, &path("track.surface[1].preset")),
            Some(&"ice".into())
        );
        set(&mut doc, &path("controller.stsmc.k1"), Some(100.into())).expect("creates tables");
        assert_eq!(get(&doc, &path("controller.stsmc.k1")), Some(&100.into()));
        // One past the end appends a table.
        set(
            &mut doc,
            &path("track.surface[2].start_s"),
            Some(4.0.into()),
        )
        .expect("append");
        assert_eq!(doc["track"]["surface"].as_array().map(Vec::len), Some(3));
        let e = set(&mut doc, &path("track.surface[9].preset"), Some("x".into())).unwrap_err();
        assert!(e.contains("3 entries") && e.contains("index 9"), "{e}");
        let e = set(&mut doc, &path("track.surface.preset"), Some("x".into())).unwrap_err();
        assert!(e.contains("`surface` is array, not a table"), "{e}");
        set(&mut doc, &path("track.surface[2]"), None).expect("remove");
        assert_eq!(doc["track"]["surface"].as_array().map(Vec::len), Some(2));
        assert_eq!(get(&doc, &path("track.curve[0]")), None);
    }

    #[test]
    fn key_paths_round_trip_and_bad_ones_say_why() {
        for s in ["a", "a.b", "track.surface[12].preset", "x[0]"] {
            assert_eq!(path(s).to_string(), s);
        }
        for (bad, why) in [
            ("", "empty"),
            ("a..b", "empty key segment"),
            ("a[x].b", "index"),
            ("a[1", "index"),
        ] {
            let e = bad.parse::<KeyPath>().unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        assert!(path("controller.smc.gamma1_per_s").starts_with(&path("controller")));
        assert!(!path("controller").starts_with(&path("controller.smc")));
        assert!(path("track.surface[1].preset").starts_with(&path("track.surface")));
        assert!(!path("track.surface[1].preset").starts_with(&path("track.surface[0]")));
    }

    #[test]
    fn cli_values_are_toml_or_bare_strings() {
        let o = Override::from_cli("a.b = [1, 2]").expect("ok");
        assert_eq!(o.value, Some(toml::Value::Array(vec![1.into(), 2.into()])));
        let o = Override::from_cli("controller.kind=smc").expect("ok");
        assert_eq!(o.value, Some("smc".into()));
        assert!(
            Override::from_cli("no-equals")
                .unwrap_err()
                .contains("KEY=VALUE")
        );
    }

    #[test]
    fn renamed_keys_are_found_with_their_indices() {
        let doc: toml::Table = toml::from_str(
            "[controller]\nkind = \"smc\"\n[[track.surface]]\nstart_s = 0.0\n[[track.surface]]\nstart_s = 1.0\ndouble_exponential = { c1 = 1.0, c2 = 1.0, a = 0.5, b_s_per_m = 1.2 }\n",
        )
        .expect("toml");
        assert_eq!(
            find_renamed(&doc),
            Some((
                "track.surface[1].double_exponential.a".into(),
                "track.surface[].double_exponential.a_s_per_m"
            ))
        );
        let clean: toml::Table = toml::from_str("[controller]\nperiod_s = 1e-3\n").expect("toml");
        assert_eq!(find_renamed(&clean), None);
    }

    #[test]
    fn locate_points_at_the_deepest_key_the_text_holds() {
        let text = "seed = 1\n\n[controller]\nkind = \"smc\"\n\n[[track.surface]]\nstart_s = 0.0\n";
        let at = Locator::new(text);
        assert_eq!(at.locate(&path("controller.kind")), Some((4, 1)));
        assert_eq!(at.locate(&path("controller.period_s")), Some((3, 2)));
        assert_eq!(at.locate(&path("track.surface[0].start_s")), Some((7, 1)));
        assert_eq!(at.locate(&path("nothing")), None);
        // A sweep's place: a quoted key holding dots, an item of a list.
        let sweep = "[axes]\n\"controller.kind\" = [\"smc\",\n  \"stsmc\"]\n";
        let place = KeyPath::root().key("axes").key("controller.kind").index(1);
        assert_eq!(place.to_string(), "axes.\"controller.kind\"[1]");
        assert_eq!(Locator::new(sweep).locate(&place), Some((3, 3)));
    }
}
