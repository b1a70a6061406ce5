//! `antislip inspect`: what a log holds. The log is streamed (two passes,
//! no copy of it in memory): the memory does not grow with its length.

use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::Result;
use serde_json::{Value, json};

use crate::cli::InspectArgs;
use crate::log::Topic;
use crate::logfile::{ChannelInfo, LogFile};
use crate::table;

fn seconds(ns: Option<u64>) -> String {
    ns.map_or_else(|| "–".to_owned(), |ns| format!("{:.6}", ns as f64 * 1e-9))
}

/// The axles of a log (the highest `/axle{i}/…` topic; 0 without any) and
/// whether it has the reference-speed estimator's `/speed`.
fn vehicle_streams(channels: &[ChannelInfo]) -> (usize, bool) {
    let topics = || channels.iter().filter_map(|c| Topic::parse(&c.topic));
    let axles = topics()
        .filter_map(|t| match t {
            Topic::Axle { axle, .. } => Some(axle + 1),
            _ => None,
        })
        .max()
        .unwrap_or(0);
    (axles, topics().any(|t| t == Topic::Speed))
}

/// `antislip inspect`.
///
/// # Errors
/// When the file cannot be read as MCAP.
pub fn inspect(args: &InspectArgs) -> Result<ExitCode> {
    let log = LogFile::open(&args.log)?;
    let channels = log.channels()?;
    let metadata = log.metadata()?;
    let (profile, library) = log.header()?;
    let messages: u64 = channels.iter().map(|c| c.message_count).sum();
    let start = channels.iter().filter_map(|c| c.start_ns).min();
    let end = channels.iter().filter_map(|c| c.end_ns).max();
    let (axles, speed) = vehicle_streams(&channels);

    if args.json {
        let value = json!({
            "file": args.log.display().to_string(),
            "bytes": log.size,
            "profile": profile,
            "library": library,
            "message_count": messages,
            "start_time_ns": start,
            "end_time_ns": end,
            "axles": axles,
            "speed_estimator": speed,
            "channels": channels.iter().map(|c| {
                let mut v = serde_json::to_value(c).unwrap_or(Value::Null);
                v["schema"] = serde_json::from_str(&c.schema).unwrap_or(Value::String(c.schema.clone()));
                v
            }).collect::<Vec<_>>(),
            "metadata": metadata,
        });
        crate::emit(&(serde_json::to_string_pretty(&value)? + "\n"))?;
        return Ok(ExitCode::SUCCESS);
    }

    let mut out = String::new();
    let _ = writeln!(out, "file      {} ({} bytes)", args.log.display(), log.size);
    let _ = writeln!(
        out,
        "library   {library}{}",
        if profile.is_empty() {
            String::new()
        } else {
            format!(", profile {profile}")
        }
    );
    let _ = writeln!(
        out,
        "messages  {messages}, simulated time {} s to {} s",
        seconds(start),
        seconds(end)
    );
    let _ = writeln!(
        out,
        "axles     {axles}{}\n",
        if speed {
            ", reference-speed estimator (/speed)"
        } else {
            ""
        }
    );
    let mut rows = vec![vec![
        "id".to_owned(),
        "topic".into(),
        "schema".into(),
        "encoding".into(),
        "fields".into(),
        "messages".into(),
        "first [s]".into(),
        "last [s]".into(),
    ]];
    for c in &channels {
        let fields = serde_json::from_str::<Value>(&c.schema)
            .ok()
            .and_then(|s| s["properties"].as_object().map(serde_json::Map::len))
            .map_or_else(|| "–".to_owned(), |n| n.to_string());
        rows.push(vec![
            c.id.to_string(),
            c.topic.clone(),
            format!("{} ({})", c.schema_name, c.schema_encoding),
            c.message_encoding.clone(),
            fields,
            c.message_count.to_string(),
            seconds(c.start_ns),
            seconds(c.end_ns),
        ]);
    }
    out.push_str(&table::render(&rows));
    out.push_str("\nmetadata\n");
    for (name, entries) in &metadata {
        let _ = writeln!(out, "  {name}");
        for (key, value) in entries {
            let lines = value.lines().count();
            if value.contains('\n') && !args.full {
                let _ = writeln!(out, "    {key} = ({lines} lines; --full prints them)");
            } else if value.contains('\n') {
                let _ = writeln!(out, "    {key} =");
                for line in value.lines() {
                    let _ = writeln!(out, "      {line}");
                }
            } else if value.starts_with('{') && !args.full {
                // A JSON object (the metrics): one line per field.
                match serde_json::from_str::<Value>(value) {
                    Ok(v) => {
                        let _ = writeln!(out, "    {key}:");
                        for (k, v) in table::flatten(&v) {
                            let _ = writeln!(out, "      {k} = {}", table::cell(&v));
                        }
                    }
                    Err(_) => {
                        let _ = writeln!(out, "    {key} = {value}");
                    }
                }
            } else {
                let _ = writeln!(out, "    {key} = {value}");
            }
        }
    }
    crate::emit(&out)?;
    Ok(ExitCode::SUCCESS)
}
