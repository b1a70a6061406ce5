//! Reading logs back: the summary, the metadata and the messages of a
//! topic as columns of numbers.

use std::collections::BTreeMap;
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

/// A log read into memory.
#[derive(Debug, Clone)]
pub struct LogFile {
    /// Where it came from.
    pub path: PathBuf,
    /// The file's bytes.
    pub bytes: Vec<u8>,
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
    /// Reads the file at `path`.
    ///
    /// # Errors
    /// When it cannot be read or is not an MCAP file.
    pub fn open(path: &Path) -> Result<Self> {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        if !bytes.starts_with(mcap::MAGIC) {
            bail!(
                "{} is not an MCAP file (no MCAP magic at its start)",
                path.display()
            );
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
        })
    }

    /// The metadata records, by name (a later record of the same name
    /// adds to an earlier one).
    ///
    /// # Errors
    /// When the summary or a record cannot be read.
    pub fn metadata(&self) -> Result<BTreeMap<String, BTreeMap<String, String>>> {
        let mut all: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
        let summary = mcap::Summary::read(&self.bytes)
            .with_context(|| format!("{}: cannot read the summary", self.path.display()))?;
        match summary {
            Some(summary) if !summary.metadata_indexes.is_empty() => {
                for index in &summary.metadata_indexes {
                    let record = mcap::read::metadata(&self.bytes, index).with_context(|| {
                        format!(
                            "{}: cannot read metadata `{}`",
                            self.path.display(),
                            index.name
                        )
                    })?;
                    all.entry(record.name).or_default().extend(record.metadata);
                }
            }
            _ => {
                // No index: scan the records.
                for record in mcap::read::LinearReader::new(&self.bytes)? {
                    if let mcap::records::Record::Metadata(m) = record? {
                        all.entry(m.name).or_default().extend(m.metadata);
                    }
                }
            }
        }
        Ok(all)
    }

    /// Every channel with its message count and time range (from a scan of
    /// the messages, so it works without a summary section).
    ///
    /// # Errors
    /// When a message cannot be read.
    pub fn channels(&self) -> Result<Vec<ChannelInfo>> {
        let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
        for message in mcap::MessageStream::new(&self.bytes)? {
            let message = message
                .with_context(|| format!("{}: cannot read a message", self.path.display()))?;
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
        if let Ok(Some(summary)) = mcap::Summary::read(&self.bytes) {
            for (id, channel) in &summary.channels {
                channels.entry(*id).or_insert_with(|| {
                    let schema = channel.schema.as_deref();
                    ChannelInfo {
                        id: *id,
                        topic: channel.topic.clone(),
                        message_encoding: channel.message_encoding.clone(),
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
            }
        }
        Ok(channels.into_values().collect())
    }

    /// The JSON messages of every topic as columns, in one pass.
    ///
    /// # Errors
    /// When a message cannot be read or is not a JSON object.
    pub fn tables(&self) -> Result<BTreeMap<String, Table>> {
        let mut tables: BTreeMap<String, Table> = BTreeMap::new();
        for message in mcap::MessageStream::new(&self.bytes)? {
            let message = message
                .with_context(|| format!("{}: cannot read a message", self.path.display()))?;
            let topic = &message.channel.topic;
            let value: Value = serde_json::from_slice(&message.data).with_context(|| {
                format!("{}: a {topic} message is not JSON", self.path.display())
            })?;
            let Value::Object(fields) = value else {
                bail!(
                    "{}: a {topic} message is not a JSON object",
                    self.path.display()
                );
            };
            if !tables.contains_key(topic) {
                tables.insert(topic.clone(), Table::default());
            }
            let Some(table) = tables.get_mut(topic) else {
                continue;
            };
            let row = table.t.len();
            table.t.push(message.log_time as f64 * 1e-9);
            for (name, value) in fields {
                let x = match value {
                    Value::Number(n) => n.as_f64().unwrap_or(f64::NAN),
                    Value::Bool(b) => f64::from(u8::from(b)),
                    _ => f64::NAN,
                };
                let column = table.columns.entry(name).or_default();
                column.resize(row, f64::NAN);
                column.push(x);
            }
        }
        for table in tables.values_mut() {
            let rows = table.t.len();
            for column in table.columns.values_mut() {
                column.resize(rows, f64::NAN);
            }
        }
        Ok(tables)
    }
}
