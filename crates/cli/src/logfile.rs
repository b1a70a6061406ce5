//! Reading logs back: the summary, the metadata and the messages of a
//! topic as columns of numbers.

use std::collections::BTreeMap;
use std::fs;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use serde_json::Value;

/// A channel of a log and what it holds.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ChannelInfo {
    /// Channel id.
    pub id: u16,
    /// Topic.
    pub topic: String,
    /// Message encoding.
    pub message_encoding: String,
    /// Schema name ("" without a schema).
    pub schema_name: String,
    /// Schema encoding ("" without a schema).
    pub schema_encoding: String,
    /// The schema text.
    #[serde(skip)]
    pub schema: String,
    /// Messages on the channel.
    pub message_count: u64,
    /// First log time \[ns\].
    pub start_ns: Option<u64>,
    /// Last log time \[ns\].
    pub end_ns: Option<u64>,
}

/// A log on disk, read as a stream: nothing holds the whole file, so the
/// memory of reading it does not grow with its length (at most one chunk,
/// about a MiB, is held at a time).
#[derive(Debug, Clone)]
pub struct LogFile {
    /// Where it is.
    pub path: PathBuf,
    /// Its size \[bytes\].
    pub size: u64,
}

/// What a linear scan of the top-level records finds (chunks left
/// compressed).
#[derive(Debug, Default)]
struct Scan {
    header: Option<(String, String)>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Schemas: id → (name, encoding, text).
    schemas: BTreeMap<u16, (String, String, String)>,
    /// Channels outside chunks (the summary's): id → channel.
    channels: BTreeMap<u16, mcap::records::Channel>,
}

/// How [`LogFile::decimated_tables`] keeps a long log's rows: per time
/// bucket of `(t1 − t0) / buckets` the first and last row and the rows
/// holding each kept column's smallest and largest value; every row in
/// the `keep_all` windows; nothing outside `[t0, t1]`.
#[derive(Debug, Clone)]
pub struct Decimation {
    /// Start of the kept time range \[s\].
    pub t0: f64,
    /// End of the kept time range \[s\].
    pub t1: f64,
    /// Buckets over the range (at least 1).
    pub buckets: usize,
    /// Windows \[s\] kept at full resolution (the zoomed panels).
    pub keep_all: Vec<(f64, f64)>,
    /// The columns kept per stream (a topic's last path segment: `plant`
    /// for `/axle1/plant`); the topics of streams not listed are skipped.
    pub columns: BTreeMap<String, Vec<String>>,
    /// Derived tables: (name, topic a, column a, topic b, column b) holds
    /// `a − b` at the times both topics have a message (`error_m_s`).
    pub differences: Vec<(String, String, String, String, String)>,
}

/// One row of a topic: its time \[s\] and its kept columns' values.
type RowValues = (f64, Vec<f64>);

/// The per-bucket state of one topic's decimation.
#[derive(Debug, Default)]
struct Decimator {
    names: Vec<String>,
    table: Table,
    bucket: Option<usize>,
    first: Option<RowValues>,
    last: Option<RowValues>,
    min: Vec<Option<RowValues>>,
    max: Vec<Option<RowValues>>,
}

impl Decimator {
    fn new(names: Vec<String>) -> Self {
        let n = names.len();
        let mut table = Table::default();
        for name in &names {
            table.columns.insert(name.clone(), Vec::new());
        }
        Self {
            names,
            table,
            min: vec![None; n],
            max: vec![None; n],
            ..Self::default()
        }
    }

    fn append(&mut self, row: &RowValues) {
        if self.table.t.last().is_some_and(|&t| t >= row.0) {
            return;
        }
        self.table.t.push(row.0);
        for (name, &x) in self.names.iter().zip(&row.1) {
            if let Some(c) = self.table.columns.get_mut(name) {
                c.push(x);
            }
        }
    }

    /// Appends the bucket's kept rows in time order and empties it.
    fn flush(&mut self) {
        let mut rows: Vec<RowValues> = Vec::new();
        rows.extend(self.first.take());
        rows.extend(self.min.iter_mut().filter_map(Option::take));
        rows.extend(self.max.iter_mut().filter_map(Option::take));
        rows.extend(self.last.take());
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        rows.dedup_by(|a, b| a.0 == b.0);
        for r in &rows {
            self.append(r);
        }
        self.bucket = None;
    }

    fn push(&mut self, row: RowValues, bucket: Option<usize>) {
        let Some(bucket) = bucket else {
            // Kept at full resolution.
            self.flush();
            self.append(&row);
            return;
        };
        if self.bucket != Some(bucket) {
            self.flush();
            self.bucket = Some(bucket);
            self.first = Some(row.clone());
        }
        for (k, &x) in row.1.iter().enumerate() {
            if !x.is_finite() {
                continue;
            }
            if self.min[k].as_ref().is_none_or(|m| x < m.1[k]) {
                self.min[k] = Some(row.clone());
            }
            if self.max[k].as_ref().is_none_or(|m| x > m.1[k]) {
                self.max[k] = Some(row.clone());
            }
        }
        self.last = Some(row);
    }
}

/// A message's fields as numbers: booleans as 0/1, anything else NaN.
fn numbers(path: &Path, topic: &str, data: &[u8]) -> Result<serde_json::Map<String, Value>> {
    let value: Value = serde_json::from_slice(data)
        .with_context(|| format!("{}: a {topic} message is not JSON", path.display()))?;
    let Value::Object(fields) = value else {
        bail!("{}: a {topic} message is not a JSON object", path.display());
    };
    Ok(fields)
}

fn number(value: Option<&Value>) -> f64 {
    match value {
        Some(Value::Number(n)) => n.as_f64().unwrap_or(f64::NAN),
        Some(Value::Bool(b)) => f64::from(u8::from(*b)),
        _ => f64::NAN,
    }
}

/// The messages of one topic as columns: booleans as 0/1.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Log time \[s\] of each message.
    pub t: Vec<f64>,
    /// Each numeric field.
    pub columns: BTreeMap<String, Vec<f64>>,
}

impl Table {
    /// The column `name`.
    ///
    /// # Errors
    /// When the topic has no such field.
    pub fn column(&self, name: &str) -> Result<&[f64]> {
        self.columns
            .get(name)
            .map(Vec::as_slice)
            .ok_or_else(|| anyhow!("the log has no field `{name}`"))
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Keeps the rows with `from <= t <= to` \[s\].
    pub fn keep_window(&mut self, from: f64, to: f64) {
        let keep: Vec<bool> = self.t.iter().map(|&t| (from..=to).contains(&t)).collect();
        let filter = |values: &mut Vec<f64>| {
            let mut k = keep.iter();
            values.retain(|_| k.next().copied().unwrap_or(false));
        };
        filter(&mut self.t);
        for column in self.columns.values_mut() {
            filter(column);
        }
    }
}

impl LogFile {
    /// Opens the file at `path` and checks its MCAP magic.
    ///
    /// # Errors
    /// When it cannot be read or is not an MCAP file.
    pub fn open(path: &Path) -> Result<Self> {
        let mut file =
            fs::File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
        let size = file
            .metadata()
            .with_context(|| format!("cannot read {}", path.display()))?
            .len();
        let mut magic = [0u8; 8];
        let n = file
            .read(&mut magic)
            .with_context(|| format!("cannot read {}", path.display()))?;
        if !magic[..n].starts_with(mcap::MAGIC) || n < mcap::MAGIC.len() {
            bail!(
                "{} is not an MCAP file (no MCAP magic at its start)",
                path.display()
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            size,
        })
    }

    fn reader(&self) -> Result<BufReader<fs::File>> {
        let file = fs::File::open(&self.path)
            .with_context(|| format!("cannot read {}", self.path.display()))?;
        Ok(BufReader::with_capacity(1 << 16, file))
    }

    /// The top-level records, chunks left compressed.
    fn scan(&self) -> Result<Scan> {
        let mut file = self.reader()?;
        let mut reader = mcap::sans_io::LinearReader::new_with_options(
            mcap::sans_io::LinearReaderOptions::default().with_emit_chunks(true),
        );
        let mut scan = Scan::default();
        let context = || format!("{}: cannot read a record", self.path.display());
        while let Some(event) = reader.next_event() {
            match event.with_context(context)? {
                mcap::sans_io::LinearReadEvent::ReadRequest(need) => {
                    let n = file.read(reader.insert(need)).with_context(context)?;
                    reader.notify_read(n);
                }
                mcap::sans_io::LinearReadEvent::Record { opcode, data } => {
                    match mcap::parse_record(opcode, data).with_context(context)? {
                        mcap::records::Record::Header(h) => {
                            scan.header.get_or_insert((h.profile, h.library));
                        }
                        mcap::records::Record::Metadata(m) => {
                            scan.metadata.entry(m.name).or_default().extend(m.metadata);
                        }
                        mcap::records::Record::Schema { header, data } => {
                            scan.schemas.insert(
                                header.id,
                                (
                                    header.name,
                                    header.encoding,
                                    String::from_utf8_lossy(&data).into_owned(),
                                ),
                            );
                        }
                        mcap::records::Record::Channel(c) => {
                            scan.channels.insert(c.id, c);
                        }
                        _ => {}
                    }
                }
            }
        }
        Ok(scan)
    }

    /// The header's profile and library ("" without a header).
    ///
    /// # Errors
    /// When a record cannot be read.
    pub fn header(&self) -> Result<(String, String)> {
        Ok(self.scan()?.header.unwrap_or_default())
    }

    /// The metadata records, by name (a later record of the same name
    /// adds to an earlier one).
    ///
    /// # Errors
    /// When a record cannot be read.
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>> {
        Ok(self.scan()?.metadata)
    }

    /// Every message in file order, streamed.
    ///
    /// # Errors
    /// When the file cannot be opened; each item when a message cannot be
    /// read.
    fn messages(&self) -> Result<impl Iterator<Item = Result<mcap::Message<'static>>> + '_> {
        let reader = mcap::io::MessageReader::new(self.reader()?);
        Ok(reader.map(move |m| {
            m.with_context(|| format!("{}: cannot read a message", self.path.display()))
        }))
    }

    /// Every channel with its message count and time range (from a scan of
    /// the messages, so it works without a summary section).
    ///
    /// # Errors
    /// When a message cannot be read.
    pub fn channels(&self) -> Result<Vec<ChannelInfo>> {
        let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
        for message in self.messages()? {
            let message = message?;
            let info = channels.entry(message.channel.id).or_insert_with(|| {
                let schema = message.channel.schema.as_deref();
                ChannelInfo {
                    id: message.channel.id,
                    topic: message.channel.topic.clone(),
                    message_encoding: message.channel.message_encoding.clone(),
                    schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                    schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                    schema: schema
                        .map(|s| String::from_utf8_lossy(&s.data).into_owned())
                        .unwrap_or_default(),
                    message_count: 0,
                    start_ns: None,
                    end_ns: None,
                }
            });
            info.message_count += 1;
            info.start_ns = Some(
                info.start_ns
                    .map_or(message.log_time, |s| s.min(message.log_time)),
            );
            info.end_ns = Some(
                info.end_ns
                    .map_or(message.log_time, |e| e.max(message.log_time)),
            );
        }
        // Channels without messages, from the summary.
        let scan = self.scan()?;
        for (id, channel) in &scan.channels {
            channels.entry(*id).or_insert_with(|| {
                let schema = scan.schemas.get(&channel.schema_id);
                ChannelInfo {
                    id: *id,
                    topic: channel.topic.clone(),
                    message_encoding: channel.message_encoding.clone(),
                    schema_name: schema.map(|s| s.0.clone()).unwrap_or_default(),
                    schema_encoding: schema.map(|s| s.1.clone()).unwrap_or_default(),
                    schema: schema.map(|s| s.2.clone()).unwrap_or_default(),
                    message_count: 0,
                    start_ns: None,
                    end_ns: None,
                }
            });
        }
        Ok(channels.into_values().collect())
    }

    /// The first and last message time \[s\] and, per topic in `topics`,
    /// the times \[s\] at which its field `field` changed (one streamed
    /// pass; only those topics' messages are parsed).
    ///
    /// # Errors
    /// When a message cannot be read.
    pub fn time_span(&self, topic: &str, field: &str) -> Result<(f64, f64, Vec<f64>)> {
        let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut changes = Vec::new();
        let mut last = None;
        for message in self.messages()? {
            let message = message?;
            let t = message.log_time as f64 * 1e-9;
            t0 = t0.min(t);
            t1 = t1.max(t);
            if message.channel.topic == topic {
                let fields = numbers(&self.path, topic, &message.data)?;
                let x = number(fields.get(field));
                if last.is_some_and(|l: f64| l.to_bits() != x.to_bits()) {
                    changes.push(t);
                }
                last = Some(x);
            }
        }
        Ok((t0, t1, changes))
    }

    /// The JSON messages of every topic as columns, decimated as they are
    /// read (see [`Decimation`]): the memory is that of the kept rows,
    /// bounded by the buckets and the full-resolution windows, whatever
    /// the log's length.
    ///
    /// # Errors
    /// When a message cannot be read or is not a JSON object.
    pub fn decimated_tables(&self, plan: &Decimation) -> Result<BTreeMap<String, Table>> {
        let mut decimators: BTreeMap<String, Decimator> = BTreeMap::new();
        let width = (plan.t1 - plan.t0) / plan.buckets.max(1) as f64;
        let bucket = |t: f64| -> Option<usize> {
            if plan.keep_all.iter().any(|&(a, b)| t >= a && t <= b) || width <= 0.0 {
                None
            } else {
                Some(((t - plan.t0) / width).floor().max(0.0) as usize)
            }
        };
        // The latest value of each difference's two sides: (t, value).
        let mut sides: Vec<[Option<(f64, f64)>; 2]> = vec![[None, None]; plan.differences.len()];
        for message in self.messages()? {
            let message = message?;
            let t = message.log_time as f64 * 1e-9;
            if t < plan.t0 || t > plan.t1 {
                continue;
            }
            let topic = message.channel.topic.as_str();
            let stream = topic.rsplit('/').next().unwrap_or(topic);
            if !plan.columns.contains_key(stream) {
                continue;
            }
            let fields = numbers(&self.path, topic, &message.data)?;
            for (k, (_, ta, ca, tb, cb)) in plan.differences.iter().enumerate() {
                for (side, (tt, cc)) in [(ta, ca), (tb, cb)].into_iter().enumerate() {
                    if tt == topic {
                        sides[k][side] = Some((t, number(fields.get(cc.as_str()))));
                    }
                }
                if let [Some((t_a, a)), Some((t_b, b))] = sides[k]
                    && (t_a - t_b).abs() <= 1e-10
                    && (t_a == t || t_b == t)
                {
                    let name = &plan.differences[k].0;
                    let d = decimators
                        .entry(name.clone())
                        .or_insert_with(|| Decimator::new(vec!["error_m_s".to_owned()]));
                    d.push((t, vec![a - b]), bucket(t));
                    sides[k] = [None, None];
                }
            }
            if !decimators.contains_key(topic) {
                let stream = topic.rsplit('/').next().unwrap_or(topic);
                let Some(names) = plan.columns.get(stream) else {
                    continue;
                };
                decimators.insert(topic.to_owned(), Decimator::new(names.clone()));
            }
            let Some(d) = decimators.get_mut(topic) else {
                continue;
            };
            let values = d.names.iter().map(|n| number(fields.get(n))).collect();
            d.push((t, values), bucket(t));
        }
        Ok(decimators
            .into_iter()
            .map(|(name, mut d)| {
                d.flush();
                (name, d.table)
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds `n` rows of two columns (a sine and a chattering square wave
    /// with one spike) at 1 ms through a decimator of `buckets` buckets
    /// over the whole span, `keep` kept whole.
    fn decimate(n: usize, buckets: usize, keep: (f64, f64)) -> (Table, Vec<RowValues>) {
        let rows: Vec<RowValues> = (0..n)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let square = if i % 2 == 0 { 0.0 } else { 8.5 };
                let spike = if i == n / 3 { 100.0 } else { 0.0 };
                (t, vec![(t * 3.0).sin() + spike, square])
            })
            .collect();
        let span = (n - 1) as f64 * 1e-3;
        let width = span / buckets as f64;
        let mut d = Decimator::new(vec!["sine".into(), "square".into()]);
        for r in &rows {
            let b = if r.0 >= keep.0 && r.0 <= keep.1 {
                None
            } else {
                Some((r.0 / width).floor() as usize)
            };
            d.push(r.clone(), b);
        }
        d.flush();
        (d.table, rows)
    }

    #[test]
    fn decimated_rows_are_bounded_and_keep_every_bucket_extreme() {
        for n in [10_000, 100_000] {
            let (table, rows) = decimate(n, 100, (2.0, 2.5));
            // 2 + 2 per column per bucket, plus the 501 rows of the window.
            assert!(table.len() <= 100 * 6 + 501, "{n}: {} rows", table.len());
            assert!(table.t.windows(2).all(|w| w[0] < w[1]), "time order");
            // Every row of the window, whatever the decimation.
            let window = table
                .t
                .iter()
                .filter(|&&t| (2.0..=2.5).contains(&t))
                .count();
            assert_eq!(window, 501);
            // The spike and both square-wave levels survive.
            let sine = table.column("sine").unwrap();
            assert!(sine.contains(&(rows[n / 3].1[0])));
            let square = table.column("square").unwrap();
            assert!(square.contains(&0.0) && square.contains(&8.5));
            // Per bucket, the kept rows hold the bucket's own extremes.
            let width = (n - 1) as f64 * 1e-3 / 100.0;
            for b in 0..100 {
                let (lo, hi) = (b as f64 * width, (b + 1) as f64 * width);
                let inside = |t: f64| t >= lo && t < hi && !(2.0..=2.5).contains(&t);
                let truth = rows.iter().filter(|r| inside(r.0)).map(|r| r.1[0]);
                let kept = table
                    .t
                    .iter()
                    .zip(sine)
                    .filter(|(t, _)| inside(**t))
                    .map(|p| *p.1);
                let max = |it: &mut dyn Iterator<Item = f64>| it.fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(
                    max(&mut truth.clone()),
                    max(&mut kept.clone()),
                    "bucket {b}"
                );
            }
        }
    }

    #[test]
    fn a_short_table_is_kept_whole() {
        let (table, rows) = decimate(150, 100, (-1.0, -1.0));
        assert!(table.len() >= 100);
        let (all, _) = decimate(150, 1000, (-1.0, -1.0));
        assert_eq!(all.len(), rows.len());
        assert_eq!(all.column("square").unwrap().len(), 150);
    }
}
