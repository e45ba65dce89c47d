//! What a bridge counts and measures, and `bridge.json`, the report it writes at the end.
//!
//! Per sample kind and direction: samples forwarded, and every sample not forwarded by
//! cause (queue full on the way out; malformed, oversized, of the wrong kind, a local publish that
//! failed). For what it receives, two HDR histograms: the **network hop** (the origin
//! bridge's `t_export_ns`, converted to the local clock with the current offset estimate,
//! to the time the sample arrived here) and the origin host's **shared-memory hop**
//! (publisher to the origin bridge, measured there on one clock). Per peer host: the clock
//! offset estimate and its uncertainty ([`crate::clock`]), and each time its bridge was
//! lost and came back (the link lease expired, or the bridge ended).

use std::collections::BTreeMap;

use hil_common::histogram::{LatencyHistogram, Summary, Unit};
use serde::Serialize;

use crate::bridge_to_bridge::{DecodeError, Kind};
use crate::clock::{Exchange, Offset, OffsetEstimator};

/// Histograms track up to this many ns (a network hop beyond 60 s is counted as 60 s).
const HIST_MAX_NS: u64 = 60_000_000_000;

/// Counts of what went out.
#[derive(Debug, Default, Clone, Serialize)]
pub struct SentCounts {
    /// Samples handed to Zenoh.
    pub forwarded: u64,
    /// Dropped by the bridge's full subscriber queue while Zenoh blocked (the link slower
    /// than the loop), counted from the publisher's sequence gaps ([`crate::export`]).
    pub dropped_queue_full: u64,
    /// Zenoh refused the put.
    pub put_errors: u64,
}

/// Counts and latencies of what came in.
#[derive(Debug, Clone)]
pub struct Received {
    /// Published locally.
    pub forwarded: u64,
    /// Payloads longer than the limit.
    pub oversized: u64,
    /// Payloads that are not one envelope, or of another version or origin.
    pub malformed: u64,
    /// Envelopes of another kind than their key expression.
    pub wrong_kind: u64,
    /// The local publish failed.
    pub publish_errors: u64,
    /// Dropped: a sample already published here, sent again by a restarted bridge
    /// ([`crate::repeats`]).
    pub repeated: u64,
    /// Network hop, ns (see the module docs).
    pub network_hop: LatencyHistogram,
    /// The origin host's shared-memory hop, ns.
    pub origin_shm_hop: LatencyHistogram,
    /// Samples that arrived before the first clock exchange (not in `network_hop`).
    pub before_offset: u64,
}

impl Default for Received {
    fn default() -> Self {
        Self {
            forwarded: 0,
            oversized: 0,
            malformed: 0,
            wrong_kind: 0,
            publish_errors: 0,
            repeated: 0,
            network_hop: LatencyHistogram::new(HIST_MAX_NS),
            origin_shm_hop: LatencyHistogram::new(HIST_MAX_NS),
            before_offset: 0,
        }
    }
}

/// One time a peer's bridge was lost, CLOCK_MONOTONIC ns of this host.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Outage {
    /// When its liveliness token went away.
    pub lost_ns: u64,
    /// When it came back (`None`: not during the run).
    pub back_ns: Option<u64>,
}

/// What a bridge knows of one peer host.
#[derive(Debug, Default, Clone)]
pub struct Peer {
    /// The clock offset filter.
    pub clock: OffsetEstimator,
    /// Clock questions that got no answer in time.
    pub clock_timeouts: u64,
    /// First time its bridge was seen, ns.
    pub seen_ns: Option<u64>,
    /// Its outages.
    pub outages: Vec<Outage>,
    /// Its bridge is up now.
    pub up: bool,
    /// The estimate over time, one entry per [`SERIES_STEP_NS`]: (this host's time ns,
    /// offset ns, uncertainty ns); clocks drift by some ppm, so a long run's latencies
    /// that span two hosts are corrected with the estimate of their time.
    pub series: Vec<(u64, i64, u64)>,
}

/// Spacing of a peer's offset series, ns.
pub const SERIES_STEP_NS: u64 = 1_000_000_000;

/// Longest offset series kept per peer (a day at one entry per second; then every other
/// entry is dropped and the spacing doubles).
pub const MAX_SERIES: usize = 86_400;

/// Everything a bridge counts (shared by its threads behind a mutex).
#[derive(Debug, Default)]
pub struct Ledger {
    /// By kind, what went out.
    pub sent: BTreeMap<KindKey, SentCounts>,
    /// By kind, what came in.
    pub received: BTreeMap<KindKey, Received>,
    /// By host, the peers.
    pub peers: BTreeMap<String, Peer>,
}

/// A [`Kind`] as a map key (ordered, named in JSON).
pub type KindKey = &'static str;

/// The JSON name of a kind.
pub fn kind_key(k: Kind) -> KindKey {
    match k {
        Kind::Sensor => "sensor",
        Kind::Command => "command",
        Kind::Setpoint => "setpoint",
        Kind::Stats => "stats",
    }
}

impl Ledger {
    /// Counts of `kind` going out.
    pub fn sent(&mut self, kind: Kind) -> &mut SentCounts {
        self.sent.entry(kind_key(kind)).or_default()
    }

    /// Counts of `kind` coming in.
    pub fn received(&mut self, kind: Kind) -> &mut Received {
        self.received.entry(kind_key(kind)).or_default()
    }

    /// The peer `host`.
    pub fn peer(&mut self, host: &str) -> &mut Peer {
        self.peers.entry(host.into()).or_default()
    }

    /// The clock offset of `host`, once known.
    pub fn offset(&self, host: &str) -> Option<Offset> {
        self.peers.get(host)?.clock.estimate()
    }

    /// Take a clock exchange with `host`, made at `now_ns`.
    pub fn clock_exchange(&mut self, host: &str, x: Exchange, now_ns: u64) {
        let p = self.peer(host);
        p.clock.add(x);
        let step = match (p.series.first(), p.series.len()) {
            (Some(first), n) if n >= 2 => (p.series[1].0 - first.0).max(SERIES_STEP_NS),
            _ => SERIES_STEP_NS,
        };
        let due = p.series.last().is_none_or(|l| now_ns >= l.0 + step);
        if due && let Some(o) = p.clock.estimate() {
            if p.series.len() >= MAX_SERIES {
                let kept: Vec<_> = p.series.iter().copied().step_by(2).collect();
                p.series = kept;
            }
            p.series.push((now_ns, o.offset_ns, o.uncertainty_ns));
        }
    }

    /// Count a payload of `kind` refused by the decoder.
    pub fn refused(&mut self, kind: Kind, e: &DecodeError) {
        let r = self.received(kind);
        match e {
            DecodeError::Oversized { .. } => r.oversized += 1,
            DecodeError::WrongKind { .. } => r.wrong_kind += 1,
            DecodeError::Malformed { .. }
            | DecodeError::Version { .. }
            | DecodeError::BadOrigin(_) => r.malformed += 1,
        }
    }

    /// A peer's bridge appeared (`up`) or went away, at `now_ns`.
    pub fn peer_presence(&mut self, host: &str, up: bool, now_ns: u64) {
        let p = self.peer(host);
        if up {
            p.seen_ns.get_or_insert(now_ns);
            if let Some(o) = p.outages.last_mut().filter(|o| o.back_ns.is_none()) {
                o.back_ns = Some(now_ns);
            }
        } else if p.up {
            p.outages.push(Outage {
                lost_ns: now_ns,
                back_ns: None,
            });
        }
        p.up = up;
    }

    /// The report of everything counted.
    pub fn report(&self, host: &str, here: Vec<String>) -> BridgeReport {
        BridgeReport {
            host: host.into(),
            here,
            sent: self.sent.clone(),
            received: self
                .received
                .iter()
                .map(|(k, r)| {
                    (
                        *k,
                        ReceivedReport {
                            forwarded: r.forwarded,
                            oversized: r.oversized,
                            malformed: r.malformed,
                            wrong_kind: r.wrong_kind,
                            publish_errors: r.publish_errors,
                            repeated: r.repeated,
                            before_offset: r.before_offset,
                            network_hop_us: r.network_hop.summary(Unit::Us),
                            network_hop_below_zero: r.network_hop.below_zero(),
                            origin_shm_hop_us: r.origin_shm_hop.summary(Unit::Us),
                        },
                    )
                })
                .collect(),
            peers: self
                .peers
                .iter()
                .map(|(h, p)| {
                    let est = p.clock.estimate();
                    (
                        h.clone(),
                        PeerReport {
                            clock_offset_ns: est.map(|o| o.offset_ns),
                            clock_uncertainty_ns: est.map(|o| o.uncertainty_ns),
                            clock_exchanges: est.map_or(0, |o| o.exchanges),
                            clock_timeouts: p.clock_timeouts,
                            outages: p.outages.clone(),
                            up_at_end: p.up,
                            clock_series: p.series.clone(),
                        },
                    )
                })
                .collect(),
            cpu: CpuUse::default(),
        }
    }

    /// Samples that crossed: sent to Zenoh plus received and published locally.
    pub fn samples_crossed(&self) -> u64 {
        self.sent.values().map(|s| s.forwarded).sum::<u64>()
            + self.received.values().map(|r| r.forwarded).sum::<u64>()
    }
}

/// `bridge.json`: one bridge's account of a run.
#[derive(Debug, Clone, Serialize)]
pub struct BridgeReport {
    /// This host.
    pub host: String,
    /// The processes on it.
    pub here: Vec<String>,
    /// By kind, what went out.
    pub sent: BTreeMap<KindKey, SentCounts>,
    /// By kind, what came in, with the hop latencies.
    pub received: BTreeMap<KindKey, ReceivedReport>,
    /// By host, the peers: clock offset (peer − this host, ns) and outages.
    pub peers: BTreeMap<String, PeerReport>,
    /// CPU time the bridge process used over its life (all threads, Zenoh's included).
    pub cpu: CpuUse,
}

/// CPU time of the bridge process, and per sample that crossed it.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct CpuUse {
    /// User time, s.
    pub user_s: f64,
    /// System time, s.
    pub system_s: f64,
    /// Samples sent plus samples received and published (every kind).
    pub samples: u64,
    /// (user + system) / samples, µs; null without samples.
    pub us_per_sample: Option<f64>,
}

impl CpuUse {
    /// `user_s` and `system_s` over `samples` (the per-sample figure only with samples).
    pub fn new(user_s: f64, system_s: f64, samples: u64) -> Self {
        let us_per_sample = (samples > 0).then(|| (user_s + system_s) * 1e6 / samples as f64);
        Self {
            user_s,
            system_s,
            samples,
            us_per_sample,
        }
    }
}

/// What came in of one kind.
#[derive(Debug, Clone, Serialize)]
pub struct ReceivedReport {
    /// Published locally.
    pub forwarded: u64,
    /// Dropped: longer than the limit.
    pub oversized: u64,
    /// Dropped: not an envelope (or another version or origin).
    pub malformed: u64,
    /// Dropped: another kind than the key expression.
    pub wrong_kind: u64,
    /// The local publish failed.
    pub publish_errors: u64,
    /// Dropped: already published here, sent again by a restarted bridge.
    pub repeated: u64,
    /// Arrived before the first clock exchange (not in the network hop).
    pub before_offset: u64,
    /// Network hop, µs.
    pub network_hop_us: Summary,
    /// Network hops that came out negative (offset error larger than the hop): recorded as 0.
    pub network_hop_below_zero: u64,
    /// The origin host's shared-memory hop, µs.
    pub origin_shm_hop_us: Summary,
}

/// One peer host.
#[derive(Debug, Clone, Serialize)]
pub struct PeerReport {
    /// Its clock − this host's clock, ns (CLOCK_MONOTONIC of each).
    pub clock_offset_ns: Option<i64>,
    /// The true offset lies within ±this of the estimate, ns.
    pub clock_uncertainty_ns: Option<u64>,
    /// Clock exchanges made.
    pub clock_exchanges: u64,
    /// Clock questions without an answer.
    pub clock_timeouts: u64,
    /// Each time its bridge was lost.
    pub outages: Vec<Outage>,
    /// Its bridge was up when this one ended.
    pub up_at_end: bool,
    /// The offset estimate over time: `[this host's ns, offset ns, uncertainty ns]`.
    pub clock_series: Vec<(u64, i64, u64)>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outages_open_when_a_peer_goes_and_close_when_it_comes_back() {
        let mut l = Ledger::default();
        l.peer_presence("target", true, 10);
        l.peer_presence("target", false, 20);
        l.peer_presence("target", false, 25);
        l.peer_presence("target", true, 30);
        l.peer_presence("target", false, 40);
        let r = l.report("sim-pc", vec!["plant".into()]);
        let p = &r.peers["target"];
        assert_eq!(p.outages.len(), 2);
        assert_eq!((p.outages[0].lost_ns, p.outages[0].back_ns), (20, Some(30)));
        assert_eq!(p.outages[1].back_ns, None);
        assert!(!p.up_at_end);
    }

    #[test]
    fn refused_payloads_are_counted_by_cause() {
        let mut l = Ledger::default();
        l.refused(Kind::Command, &DecodeError::Oversized { len: 9000 });
        l.refused(
            Kind::Command,
            &DecodeError::Malformed {
                len: 3,
                why: "x".into(),
            },
        );
        l.refused(Kind::Command, &DecodeError::Version { got: 9 });
        l.refused(
            Kind::Command,
            &DecodeError::WrongKind {
                expected: Kind::Command,
                got: Kind::Sensor,
            },
        );
        let r = &l.report("h", vec![]).received["command"];
        assert_eq!(
            (r.oversized, r.malformed, r.wrong_kind, r.forwarded),
            (1, 2, 1, 0)
        );
    }
}
