//! `/metrics` in the Prometheus text format (0.0.4), encoded by `prometheus-client`: the
//! store's counts (one read per scrape), then the collector the rest of the process hands
//! the API (its workers' counters), then the process's uptime.

use std::fmt;
use std::sync::Arc;
use std::time::Duration;

use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, NoLabelSet, prometheus_text};
use prometheus_client::metrics::MetricType;
use prometheus_client::registry::Registry;

use crate::store::{JobStatus, StoreStats, TrialStatus};

/// The `Content-Type` of the answer.
pub const CONTENT_TYPE: &str = prometheus_text::CONTENT_TYPE;

/// A counter without labels; `name` without the `_total` the encoding appends.
pub fn counter(encoder: &mut DescriptorEncoder, name: &str, help: &str, value: u64) -> fmt::Result {
    encoder
        .encode_descriptor(name, help, None, MetricType::Counter)?
        .encode_counter::<NoLabelSet, _, u64>(&value, None)
}

/// A counter with one label, a sample per value of it, in the given order; `name` without
/// the `_total` the encoding appends.
pub fn labelled_counter(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    label: &str,
    samples: &[(&str, u64)],
) -> fmt::Result {
    let mut metric = encoder.encode_descriptor(name, help, None, MetricType::Counter)?;
    for &(value, count) in samples {
        metric
            .encode_family(&[(label, value)])?
            .encode_counter::<NoLabelSet, _, u64>(&count, None)?;
    }
    Ok(())
}

/// A gauge without labels.
fn gauge(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    value: impl prometheus_client::encoding::EncodeGaugeValue,
) -> fmt::Result {
    encoder
        .encode_descriptor(name, help, None, MetricType::Gauge)?
        .encode_gauge(&value)
}

/// A gauge with a `status` sample per status, in the given order.
fn gauge_by_status(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    samples: impl IntoIterator<Item = (&'static str, u64)>,
) -> fmt::Result {
    let mut metric = encoder.encode_descriptor(name, help, None, MetricType::Gauge)?;
    for (status, count) in samples {
        metric
            .encode_family(&[("status", status)])?
            .encode_gauge(&count)?;
    }
    Ok(())
}

/// The store's counts as read for one scrape.
#[derive(Debug)]
struct StoreCounts(StoreStats);

impl Collector for StoreCounts {
    fn encode(&self, mut encoder: DescriptorEncoder) -> fmt::Result {
        let stats = &self.0;
        // Every status, the ones without rows at 0.
        gauge_by_status(
            &mut encoder,
            "evojump_jobs",
            "Jobs by status.",
            JobStatus::ALL.map(|status| (status.as_str(), count(&stats.jobs, status))),
        )?;
        gauge_by_status(
            &mut encoder,
            "evojump_trials",
            "Trials by status.",
            TrialStatus::ALL.map(|status| (status.as_str(), count(&stats.trials, status))),
        )?;
        gauge(
            &mut encoder,
            "evojump_generation_rows",
            "Generation rows stored.",
            stats.generations,
        )?;
        gauge(
            &mut encoder,
            "evojump_stored_evaluations",
            "Simulations recorded by all trials.",
            stats.evaluations,
        )
    }
}

fn count<S: PartialEq>(counts: &[(S, u64)], status: S) -> u64 {
    counts
        .iter()
        .find(|(s, _)| *s == status)
        .map_or(0, |(_, n)| *n)
}

/// The rest of the process's collector, shared by every scrape.
#[derive(Debug)]
struct Process(Arc<dyn Collector>);

impl Collector for Process {
    fn encode(&self, encoder: DescriptorEncoder) -> fmt::Result {
        self.0.encode(encoder)
    }
}

/// Seconds since the process started, to the millisecond.
#[derive(Debug)]
struct Uptime(f64);

impl Collector for Uptime {
    fn encode(&self, mut encoder: DescriptorEncoder) -> fmt::Result {
        gauge(
            &mut encoder,
            "evojump_uptime_seconds",
            "Seconds since this process started.",
            self.0,
        )
    }
}

/// The text of one scrape.
pub(crate) fn render(
    stats: StoreStats,
    process: Option<&Arc<dyn Collector>>,
    uptime: Duration,
) -> Result<String, fmt::Error> {
    let mut registry = Registry::default();
    registry.register_collector(Box::new(StoreCounts(stats)));
    if let Some(process) = process {
        registry.register_collector(Box::new(Process(process.clone())));
    }
    registry.register_collector(Box::new(Uptime(uptime.as_millis() as f64 / 1000.0)));
    let mut text = String::new();
    prometheus_text::encode(&mut text, &registry)?;
    Ok(text)
}
