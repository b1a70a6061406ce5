//! The MCAP log of a run: one channel per [`Topic`] (`/vehicle`, `/track`,
//! `/speed` with a reference-speed estimator, and `/axle{i}/plant`,
//! `/axle{i}/sensors`, `/axle{i}/estimator`, `/axle{i}/controller` for each
//! axle i = 1..n), JSON messages with `jsonschema` schemas (so Foxglove's
//! Plot panel sees every field), log and publish time = simulated time in
//! ns, metadata records for the scenario and the summary, zstd with fixed
//! settings so that the same run gives the same bytes.

use std::collections::BTreeMap;
use std::fs;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use antislip_sim::{
    AxleStream, ControllerSample, EstimatorSample, MAX_AXLES, PlantSample, Recorder, SensorSample,
    SpeedSample, Stream, TrackSample, VehicleSample,
};
use anyhow::{Context, Result, anyhow, bail};
use serde::Serialize;
use serde_json::{Map, Value, json};

/// The version written into every log.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// Schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Target uncompressed chunk size \[bytes\].
pub const CHUNK_SIZE: u64 = 1024 * 1024;
/// zstd level.
pub const ZSTD_LEVEL: u32 = 3;

/// Name of the metadata record with the tool version.
pub const META_ANTISLIP: &str = "antislip";
/// Name of the metadata record with the scenario.
pub const META_SCENARIO: &str = "scenario";
/// Name of the metadata record with the run's outcome and metrics.
pub const META_SUMMARY: &str = "summary";

/// A channel of the log: one of the vehicle's streams, or one stream of
/// one axle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `/vehicle`: [`VehicleSample`], every control period.
    Vehicle,
    /// `/track`: [`TrackSample`], every control period.
    Track,
    /// `/speed`: [`SpeedSample`], every control period of a scenario with a
    /// reference-speed estimator (model §10); absent otherwise.
    Speed,
    /// `/axle{axle + 1}/{stream}`.
    Axle {
        /// The axle, counted from 0 (the leading axle); the topic counts
        /// from 1.
        axle: usize,
        /// Which of its streams.
        stream: AxleStream,
    },
}

impl Topic {
    /// Every topic of a run with `axles` axles, in channel order: `/vehicle`,
    /// `/track`, then each axle's four streams, then `/speed` if `speed`.
    pub fn of_run(axles: usize, speed: bool) -> Vec<Self> {
        let mut topics = vec![Self::Vehicle, Self::Track];
        for axle in 0..axles {
            topics.extend(AxleStream::ALL.map(|stream| Self::Axle { axle, stream }));
        }
        if speed {
            topics.push(Self::Speed);
        }
        topics
    }

    /// The recorded stream it carries (its name is the topic's last part).
    pub const fn stream(self) -> Stream {
        match self {
            Self::Vehicle => Stream::Vehicle,
            Self::Track => Stream::Track,
            Self::Speed => Stream::Speed,
            Self::Axle { stream, .. } => Stream::Axle(stream),
        }
    }

    /// The topic of one of the car's streams; `None` for a per-axle one.
    pub const fn of_car(stream: Stream) -> Option<Self> {
        match stream {
            Stream::Vehicle => Some(Self::Vehicle),
            Stream::Track => Some(Self::Track),
            Stream::Speed => Some(Self::Speed),
            Stream::Axle(_) => None,
        }
    }

    /// The topic's name: `/vehicle`, `/track`, `/speed`, `/axle1/plant`, …
    /// (`/` and the stream's name; an axle's streams under `/axle{i}`).
    pub fn name(self) -> String {
        match self {
            Self::Axle { axle, stream } => format!("/axle{}/{}", axle + 1, stream.name()),
            car => format!("/{}", car.stream().name()),
        }
    }

    /// The topic a name denotes (the inverse of [`Topic::name`]); `None`
    /// for a name this tool does not write.
    pub fn parse(name: &str) -> Option<Self> {
        let rest = name.strip_prefix('/')?;
        if let Some(car) = Stream::from_name(rest).and_then(Self::of_car) {
            return Some(car);
        }
        let (number, stream) = rest.strip_prefix("axle")?.split_once('/')?;
        // Canonical numbers only: 1, 2, …, not 01 or +1.
        if number.starts_with('0') || !number.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let axle = number.parse::<usize>().ok()?.checked_sub(1)?;
        let stream = Stream::from_name(stream)?.axle()?;
        Some(Self::Axle { axle, stream })
    }

    /// The schema's name (shared by every axle's channel of a stream).
    pub const fn schema_name(self) -> &'static str {
        match self {
            Self::Vehicle => "antislip.VehicleSample",
            Self::Track => "antislip.TrackSample",
            Self::Speed => "antislip.SpeedSample",
            Self::Axle { stream, .. } => match stream {
                AxleStream::Plant => "antislip.PlantSample",
                AxleStream::Sensors => "antislip.SensorSample",
                AxleStream::Estimator => "antislip.EstimatorSample",
                AxleStream::Controller => "antislip.ControllerSample",
            },
        }
    }

    /// The JSON schema of the topic's messages, generated from its sample
    /// type (see [`json_schema`]).
    pub fn schema(self) -> Value {
        let name = self.schema_name();
        match self {
            Self::Vehicle => json_schema::<VehicleSample>(name),
            Self::Track => json_schema::<TrackSample>(name),
            Self::Speed => json_schema::<SpeedSample>(name),
            Self::Axle { stream, .. } => match stream {
                AxleStream::Plant => json_schema::<PlantSample>(name),
                AxleStream::Sensors => json_schema::<SensorSample>(name),
                AxleStream::Estimator => json_schema::<EstimatorSample>(name),
                AxleStream::Controller => json_schema::<ControllerSample>(name),
            },
        }
    }
}

/// The JSON schema of a flat sample struct, generated by serialising its
/// default value: numbers become `"number"`, booleans `"boolean"`; every
/// field is required and no other is allowed. Field order follows
/// serde_json's map order.
///
/// # Panics
/// If `T` is not a flat struct of numbers and booleans (a programming
/// error caught by the tests).
pub fn json_schema<T: Serialize + Default>(title: &str) -> Value {
    let value = serde_json::to_value(T::default()).unwrap_or(Value::Null);
    let Value::Object(fields) = value else {
        panic!("{title}: a sample must serialise to a JSON object");
    };
    let mut properties = Map::new();
    for (name, value) in &fields {
        let kind = match value {
            Value::Number(_) => "number",
            Value::Bool(_) => "boolean",
            other => panic!("{title}.{name}: unsupported sample field {other}"),
        };
        properties.insert(name.clone(), json!({ "type": kind }));
    }
    let required: Vec<&String> = fields.keys().collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    })
}

/// Simulated time \[s\] as an MCAP timestamp \[ns\].
pub fn time_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        // Saturates above u64::MAX ns (585 years), which no run reaches.
        (t * 1e9).round() as u64
    } else {
        0
    }
}

/// A channel of the log being written.
#[derive(Debug, Clone, Copy)]
struct Channel {
    id: u16,
    /// The next message's sequence number (per channel, from 0).
    sequence: u32,
}

/// Writes a run's samples as MCAP. Recorder methods cannot fail, so the
/// first error is kept and returned by [`LogWriter::finish`].
///
/// The channels follow the run: [`Recorder::start`] adds `/vehicle`,
/// `/track` and the four channels of each axle; `/speed` is added on the
/// first reference-speed sample (runs without an estimator have none).
/// Schemas are written once and shared by every axle's channel of a
/// stream. A sample before `start`, a second `start`, or an axle beyond
/// the count given to `start` is an error.
pub struct LogWriter<W: Write + Seek> {
    writer: mcap::Writer<W>,
    /// `None` until [`Recorder::start`].
    vehicle: Option<Channel>,
    track: Option<Channel>,
    speed: Option<Channel>,
    /// Per axle, its channels in [`AxleStream::ALL`] order.
    axles: Vec<[Channel; AxleStream::ALL.len()]>,
    buffer: Vec<u8>,
    last_time_ns: u64,
    error: Option<anyhow::Error>,
}

impl<W: Write + Seek> LogWriter<W> {
    /// Starts a log on `w`: the header. The channels come with
    /// [`Recorder::start`].
    ///
    /// # Errors
    /// When writing to `w` fails.
    pub fn new(w: W) -> Result<Self> {
        let options = mcap::WriteOptions::new()
            .profile("")
            .library(format!("antislip {VERSION}"))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            // Single-threaded zstd: output independent of the machine.
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE));
        let writer = options.create(w).context("cannot start the MCAP log")?;
        Ok(Self {
            writer,
            vehicle: None,
            track: None,
            speed: None,
            axles: Vec::new(),
            buffer: Vec::with_capacity(1024),
            last_time_ns: 0,
            error: None,
        })
    }

    /// Adds the channel of `topic` (and its schema, once).
    fn add_channel(&mut self, topic: Topic) -> Result<Channel> {
        let schema = serde_json::to_vec(&topic.schema())?;
        // The writer returns the id of an identical schema already written.
        let schema_id = self
            .writer
            .add_schema(topic.schema_name(), SCHEMA_ENCODING, &schema)?;
        let id = self.writer.add_channel(
            schema_id,
            &topic.name(),
            MESSAGE_ENCODING,
            &BTreeMap::new(),
        )?;
        Ok(Channel { id, sequence: 0 })
    }

    fn add_run_channels(&mut self, axles: usize) -> Result<()> {
        if self.vehicle.is_some() {
            bail!("the run started twice");
        }
        if !(1..=MAX_AXLES).contains(&axles) {
            bail!("a run has 1 to {MAX_AXLES} axles, not {axles}");
        }
        self.vehicle = Some(self.add_channel(Topic::Vehicle)?);
        self.track = Some(self.add_channel(Topic::Track)?);
        for axle in 0..axles {
            let mut channels = [Channel { id: 0, sequence: 0 }; AxleStream::ALL.len()];
            for stream in AxleStream::ALL {
                channels[stream.index()] = self.add_channel(Topic::Axle { axle, stream })?;
            }
            self.axles.push(channels);
        }
        Ok(())
    }

    fn fail(&mut self, e: anyhow::Error) {
        if self.error.is_none() {
            self.error = Some(e);
        }
    }

    /// The channel of `topic`, adding `/speed` on first use.
    fn channel(&mut self, topic: Topic) -> Result<&mut Channel> {
        if self.vehicle.is_none() {
            bail!(
                "a {} sample came before the run started (Recorder::start)",
                topic.name()
            );
        }
        if topic == Topic::Speed && self.speed.is_none() {
            self.speed = Some(self.add_channel(Topic::Speed)?);
        }
        let axles = self.axles.len();
        let channel = match topic {
            Topic::Vehicle => self.vehicle.as_mut(),
            Topic::Track => self.track.as_mut(),
            Topic::Speed => self.speed.as_mut(),
            Topic::Axle { axle, stream } => self
                .axles
                .get_mut(axle)
                .map(|channels| &mut channels[stream.index()]),
        };
        channel.ok_or_else(|| anyhow!("a {} sample in a run of {axles} axle(s)", topic.name()))
    }

    /// Writes one message on `topic` at simulated time `t` \[s\]. Times are
    /// kept non-decreasing across the log.
    pub fn write<T: Serialize>(&mut self, topic: Topic, t: f64, sample: &T) {
        if self.error.is_some() {
            return;
        }
        let ns = time_ns(t).max(self.last_time_ns);
        self.last_time_ns = ns;
        self.buffer.clear();
        if let Err(e) = serde_json::to_writer(&mut self.buffer, sample) {
            let context = format!("cannot encode a {} message", topic.name());
            return self.fail(anyhow::Error::new(e).context(context));
        }
        let channel = match self.channel(topic) {
            Ok(c) => c,
            Err(e) => return self.fail(e.context("cannot log the run")),
        };
        let header = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: channel.sequence,
            log_time: ns,
            publish_time: ns,
        };
        channel.sequence = channel.sequence.wrapping_add(1);
        if let Err(e) = self.writer.write_to_known_channel(&header, &self.buffer) {
            let context = format!("cannot write a {} message", topic.name());
            self.fail(anyhow::Error::new(e).context(context));
        }
    }

    /// Adds a metadata record.
    ///
    /// # Errors
    /// When writing fails.
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<()> {
        // An earlier write failed: its error is the cause, not this one's
        // ("attempted another write after a write method failed").
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: name.to_owned(),
                metadata: entries,
            })
            .with_context(|| format!("cannot write the `{name}` metadata"))
    }

    /// Writes the summary section and returns the underlying writer.
    ///
    /// # Errors
    /// The first error of any earlier write, or of finishing.
    pub fn finish(mut self) -> Result<W> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.writer.finish().context("cannot finish the MCAP log")?;
        Ok(self.writer.into_inner())
    }
}

impl<W: Write + Seek> Recorder for LogWriter<W> {
    fn start(&mut self, axles: usize) {
        if self.error.is_none()
            && let Err(e) = self.add_run_channels(axles)
        {
            self.fail(e.context("cannot start the log's channels"));
        }
    }
    fn vehicle(&mut self, t: f64, sample: &VehicleSample) {
        self.write(Topic::Vehicle, t, sample);
    }
    fn speed(&mut self, t: f64, sample: &SpeedSample) {
        self.write(Topic::Speed, t, sample);
    }
    fn plant(&mut self, t: f64, axle: usize, sample: &PlantSample) {
        let stream = AxleStream::Plant;
        self.write(Topic::Axle { axle, stream }, t, sample);
    }
    fn sensors(&mut self, t: f64, axle: usize, sample: &SensorSample) {
        let stream = AxleStream::Sensors;
        self.write(Topic::Axle { axle, stream }, t, sample);
    }
    fn estimator(&mut self, t: f64, axle: usize, sample: &EstimatorSample) {
        let stream = AxleStream::Estimator;
        self.write(Topic::Axle { axle, stream }, t, sample);
    }
    fn controller(&mut self, t: f64, axle: usize, sample: &ControllerSample) {
        let stream = AxleStream::Controller;
        self.write(Topic::Axle { axle, stream }, t, sample);
    }
    fn track(&mut self, t: f64, sample: &TrackSample) {
        self.write(Topic::Track, t, sample);
    }
}

/// A log file being written: a temporary file beside the final name,
/// renamed onto it by [`PendingFile::commit`]; dropped without commit, the
/// temporary file is removed, so a failed run leaves nothing behind.
pub struct PendingFile {
    temp: tempfile::NamedTempFile,
    target: PathBuf,
    /// Removed if the process quits on a signal.
    _registered: crate::safety::Registered,
}

impl PendingFile {
    /// Creates the temporary file in `target`'s directory (which must exist).
    ///
    /// # Errors
    /// When the directory is missing or not writable.
    pub fn create(target: &Path) -> Result<Self> {
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            bail!(
                "cannot write {}: the directory {} does not exist",
                target.display(),
                dir.display()
            );
        }
        // The final rename would replace whatever is there: only ever a
        // regular file (never a directory, a device such as /dev/null, …).
        if let Ok(meta) = fs::symlink_metadata(target)
            && !meta.is_file()
        {
            bail!(
                "cannot write {}: it exists and is not a regular file (give a file name)",
                target.display()
            );
        }
        let stem = target
            .file_name()
            .map_or_else(|| "log".into(), |n| n.to_string_lossy().into_owned());
        let prefix = format!(".{stem}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".part");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            // A log is an ordinary file, not a private temporary one; a
            // file replaced keeps its mode (a 0600 output stays 0600).
            let mode = fs::metadata(target)
                .ok()
                .filter(fs::Metadata::is_file)
                .map_or(0o644, |m| m.permissions().mode() & 0o7777);
            builder.permissions(fs::Permissions::from_mode(mode));
        }
        let temp = builder
            .tempfile_in(&dir)
            .with_context(|| format!("cannot create a file in {}", dir.display()))?;
        Ok(Self {
            _registered: crate::safety::register(temp.path()),
            temp,
            target: target.to_path_buf(),
        })
    }

    /// A buffered writer on the temporary file.
    ///
    /// # Errors
    /// When the file cannot be duplicated.
    pub fn writer(&self) -> Result<BufWriter<fs::File>> {
        Ok(BufWriter::with_capacity(
            1 << 20,
            self.temp.as_file().try_clone()?,
        ))
    }

    /// Flushes `writer` and renames the file onto the target name.
    ///
    /// # Errors
    /// When flushing or renaming fails (the temporary file is then removed).
    pub fn commit(self, writer: BufWriter<fs::File>) -> Result<()> {
        let file = writer
            .into_inner()
            .map_err(|e| e.into_error())
            .with_context(|| format!("cannot write {}", self.target.display()))?;
        drop(file);
        self.temp
            .persist(&self.target)
            .map_err(|e| e.error)
            .with_context(|| format!("cannot rename the log onto {}", self.target.display()))?;
        Ok(())
    }
}

/// The metadata of a run's log.
#[derive(Debug, Clone)]
pub struct RunMetadata {
    /// Scenario name.
    pub name: String,
    /// Scenario file, as given.
    pub file: String,
    /// Seed.
    pub seed: u64,
    /// Controller kind.
    pub controller: String,
    /// Controller discretisation.
    pub discretisation: String,
    /// The overrides applied, `key=value`.
    pub overrides: Vec<String>,
    /// The scenario text (after overrides).
    pub toml: String,
}

impl RunMetadata {
    /// The `scenario` record.
    pub fn scenario_record(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("name".into(), self.name.clone());
        m.insert("file".into(), self.file.clone());
        m.insert("seed".into(), self.seed.to_string());
        m.insert("controller".into(), self.controller.clone());
        m.insert("discretisation".into(), self.discretisation.clone());
        m.insert(
            "overrides".into(),
            serde_json::to_string(&self.overrides).unwrap_or_default(),
        );
        m.insert("toml".into(), self.toml.clone());
        m
    }
}

/// The `antislip` record.
pub fn antislip_record() -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("version".into(), VERSION.to_owned());
    m.insert(
        "time_unit".into(),
        "log_time = publish_time = simulated time [ns]".into(),
    );
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    #[test]
    fn schemas_list_every_field_of_the_sample() {
        let topic = Topic::Axle {
            axle: 0,
            stream: AxleStream::Controller,
        };
        let schema = topic.schema();
        let props = schema["properties"].as_object().unwrap();
        let sample = serde_json::to_value(ControllerSample::default()).unwrap();
        assert_eq!(props.len(), sample.as_object().unwrap().len());
        assert_eq!(props["limit"]["type"], "number");
        assert_eq!(props["fallback"]["type"], "boolean");
        assert_eq!(schema["required"].as_array().unwrap().len(), props.len());
        assert_eq!(schema["additionalProperties"], false);
    }

    #[test]
    fn a_failed_commit_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("run.mcap");
        let pending = PendingFile::create(&target).unwrap();
        let mut w = pending.writer().unwrap();
        w.write_all(b"partial").unwrap();
        // Something takes the name while the run goes on: the rename fails.
        fs::create_dir(&target).unwrap();
        assert!(pending.commit(w).is_err());
        let names: Vec<_> = fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["run.mcap"]);
        assert!(target.is_dir());
    }

    #[test]
    fn only_regular_files_are_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let err = PendingFile::create(dir.path()).err().unwrap();
        assert!(format!("{err:#}").contains("not a regular file"));
        let file = dir.path().join("old.mcap");
        fs::write(&file, b"old").unwrap();
        let pending = PendingFile::create(&file).unwrap();
        let mut w = pending.writer().unwrap();
        w.write_all(b"new").unwrap();
        pending.commit(w).unwrap();
        assert_eq!(fs::read(&file).unwrap(), b"new");
    }

    #[test]
    fn times_round_to_nanoseconds() {
        assert_eq!(time_ns(0.001), 1_000_000);
        assert_eq!(time_ns(2.016), 2_016_000_000);
        assert_eq!(time_ns(-1.0), 0);
        assert_eq!(time_ns(f64::NAN), 0);
    }

    #[test]
    fn topic_names_round_trip() {
        let topics = Topic::of_run(MAX_AXLES, true);
        assert_eq!(topics.len(), 3 + 4 * MAX_AXLES);
        for topic in &topics {
            assert_eq!(
                Topic::parse(&topic.name()),
                Some(*topic),
                "{}",
                topic.name()
            );
        }
        let names: Vec<String> = Topic::of_run(2, false).iter().map(|t| t.name()).collect();
        assert_eq!(
            names,
            [
                "/vehicle",
                "/track",
                "/axle1/plant",
                "/axle1/sensors",
                "/axle1/estimator",
                "/axle1/controller",
                "/axle2/plant",
                "/axle2/sensors",
                "/axle2/estimator",
                "/axle2/controller",
            ]
        );
        for bad in [
            "/plant",
            "/axle0/plant",
            "/axle01/plant",
            "/axle+1/plant",
            "/axle1/plants",
            "/axle1",
            "/axle/plant",
            "/axle1/plant/x",
        ] {
            assert_eq!(Topic::parse(bad), None, "{bad}");
        }
    }

    /// What a log in memory holds, per topic: (schema name, messages, the
    /// sequences in file order, the log times).
    fn read_back(bytes: &[u8]) -> BTreeMap<String, (String, Vec<u32>, Vec<u64>)> {
        let mut out: BTreeMap<String, (String, Vec<u32>, Vec<u64>)> = BTreeMap::new();
        for m in mcap::MessageStream::new(bytes).unwrap() {
            let m = m.unwrap();
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            assert!(v.is_object());
            let entry = out.entry(m.channel.topic.clone()).or_default();
            entry.0 = m.channel.schema.as_ref().unwrap().name.clone();
            entry.1.push(m.sequence);
            entry.2.push(m.log_time);
        }
        out
    }

    /// A run of `axles` axles, 100 control periods, the estimator every
    /// fourth, the reference-speed estimator if `speed`.
    fn fake_run(axles: usize, speed: bool) -> Vec<u8> {
        let mut log = LogWriter::new(Cursor::new(Vec::new())).unwrap();
        log.start(axles);
        for k in 0..100 {
            let t = f64::from(k) * 1e-3;
            if speed {
                log.speed(t, &SpeedSample::default());
            }
            for axle in 0..axles {
                if k % 4 == 0 {
                    log.estimator(t, axle, &EstimatorSample::default());
                }
                let plant = PlantSample {
                    speed_m_s: 20.0 - t,
                    slip_m_s: axle as f64,
                    ..Default::default()
                };
                log.plant(t, axle, &plant);
                log.sensors(t, axle, &SensorSample::default());
                log.controller(t, axle, &ControllerSample::default());
            }
            log.vehicle(t, &VehicleSample::default());
            log.track(t, &TrackSample::default());
        }
        log.metadata(META_ANTISLIP, antislip_record()).unwrap();
        log.finish().unwrap().into_inner()
    }

    #[test]
    fn a_log_round_trips_through_memory() {
        for (axles, speed) in [(1, false), (4, true), (MAX_AXLES, false)] {
            let bytes = fake_run(axles, speed);
            let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
            let stats = summary.stats.unwrap();
            let channels = 2 + 4 * axles + usize::from(speed);
            assert_eq!(stats.channel_count as usize, channels);
            // One schema per sample type, shared by the axles.
            assert_eq!(stats.schema_count, 6 + u16::from(speed));
            assert_eq!(stats.message_end_time, 99_000_000);
            let topics = read_back(&bytes);
            let expected: Vec<String> = Topic::of_run(axles, speed)
                .iter()
                .map(|t| t.name())
                .collect();
            let mut sorted = expected.clone();
            sorted.sort();
            assert_eq!(topics.keys().cloned().collect::<Vec<_>>(), sorted);
            // Channel ids in the order of Topic::of_run.
            let mut by_id: Vec<(u16, String)> = summary
                .channels
                .iter()
                .map(|(id, c)| (*id, c.topic.clone()))
                .collect();
            by_id.sort();
            assert_eq!(by_id.into_iter().map(|c| c.1).collect::<Vec<_>>(), expected);
            let mut total = 0;
            for (name, (schema, sequences, times)) in &topics {
                let topic = Topic::parse(name).unwrap();
                assert_eq!(schema, topic.schema_name());
                let n = match topic {
                    Topic::Axle {
                        stream: AxleStream::Estimator,
                        ..
                    } => 25,
                    _ => 100,
                };
                assert_eq!(sequences.len(), n, "{name}");
                assert!(sequences.iter().copied().eq(0..n as u32), "{name}");
                assert!(times.windows(2).all(|w| w[0] <= w[1]), "{name}");
                total += n;
            }
            assert_eq!(stats.message_count as usize, total);
            let mut last = 0;
            for m in mcap::MessageStream::new(&bytes).unwrap() {
                let m = m.unwrap();
                assert!(m.log_time >= last);
                last = m.log_time;
            }
            // The same run, the same bytes.
            assert!(fake_run(axles, speed) == bytes);
        }
    }

    #[test]
    fn a_run_logs_every_stream_of_the_simulators_list_and_no_other() {
        // A four-axle scenario with a reference-speed estimator, shortened.
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../scenarios/metro-4-low-adhesion-kalman.toml"
        );
        let short = ["simulation.duration_s=0.1", "demand.start_s=0"]
            .map(|o| antislip_sim::Override::from_cli(o).unwrap());
        let scenario = antislip_sim::Scenario::from_file(path)
            .unwrap()
            .with_overrides(&short)
            .unwrap();
        let mut log = LogWriter::new(Cursor::new(Vec::new())).unwrap();
        antislip_sim::run(&scenario, &mut log);
        let topics = read_back(&log.finish().unwrap().into_inner());
        // The topics the owner's list asks for: `/{name}` for the car's
        // streams, `/axle{i}/{name}` for the per-axle ones, axles 1..=4.
        let mut expected: Vec<String> = Vec::new();
        for stream in Stream::ALL {
            if stream.axle().is_some() {
                expected.extend((1..=4).map(|i| format!("/axle{i}/{}", stream.name())));
            } else {
                expected.push(format!("/{}", stream.name()));
            }
        }
        expected.sort();
        let logged: Vec<String> = topics.keys().cloned().collect();
        assert_eq!(logged, expected);
        for (name, (_, sequences, _)) in &topics {
            assert!(!sequences.is_empty(), "{name} has no message");
        }
    }

    #[test]
    fn samples_of_axles_the_run_lacks_are_an_error() {
        let mut log = LogWriter::new(Cursor::new(Vec::new())).unwrap();
        log.start(2);
        log.plant(0.0, 2, &PlantSample::default());
        let err = format!("{:#}", log.finish().err().unwrap());
        assert!(err.contains("/axle3/plant"), "{err}");
        assert!(err.contains("2 axle(s)"), "{err}");

        let mut log = LogWriter::new(Cursor::new(Vec::new())).unwrap();
        log.track(0.0, &TrackSample::default());
        let err = format!("{:#}", log.finish().err().unwrap());
        assert!(err.contains("before the run started"), "{err}");

        for axles in [0, MAX_AXLES + 1] {
            let mut log = LogWriter::new(Cursor::new(Vec::new())).unwrap();
            log.start(axles);
            let err = format!("{:#}", log.finish().err().unwrap());
            assert!(err.contains(&format!("not {axles}")), "{err}");
        }

        let mut log = LogWriter::new(Cursor::new(Vec::new())).unwrap();
        log.start(1);
        log.start(1);
        let err = format!("{:#}", log.finish().err().unwrap());
        assert!(err.contains("twice"), "{err}");
    }
}
