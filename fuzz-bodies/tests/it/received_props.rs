//! Property tests of the samples the processes receive over shared memory (plain
//! `#[repr(C)]` data a faulty or hostile publisher of the same user can fill with any bit
//! pattern): sensor samples and setpoints fed to the controller loop and the monitor's
//! recorder, commands offered to the plant's watchdog (the Modbus actuator guard has its
//! own, `plant/tests/it/codec_props.rs`).
//! Any value in any field (NaN, ±∞, subnormals in every float, any `k`, `seq`, time,
//! quality and flags) is either accepted as valid or refused and counted, never applied to
//! the actuator, never a panic (the checks are those of `hil_fuzz_bodies::received::check`).

use hil_common::samples::{SensorSample, Setpoint, quality};
use hil_fuzz_bodies::received::{Feed, check};
use proptest::prelude::*;

/// Any float, with the special values often.
fn float() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -4.0f64..4.0,
        2 => any::<u64>().prop_map(f64::from_bits),
        2 => prop::sample::select(vec![
            f64::NAN, -f64::NAN, f64::from_bits(0x7ff0_0000_0000_0001), f64::INFINITY,
            f64::NEG_INFINITY, 5e-324, -5e-324, 1e-310, f64::MIN_POSITIVE, 0.0, -0.0,
            f64::MAX, f64::MIN, 1e300, -1e300,
        ]),
    ]
}

/// Any u64, with the extremes often.
fn word() -> impl Strategy<Value = u64> {
    prop_oneof![
        3 => 0u64..1_000,
        2 => any::<u64>(),
        1 => prop::sample::select(vec![0, 1, u64::MAX, u64::MAX - 1, 1 << 63, (1 << 63) - 1]),
    ]
}

/// A sensor sample for tick `i` of the run, or with any `k`; any value in every other field.
fn sensor(i: u64) -> impl Strategy<Value = SensorSample> {
    (
        (
            word(),
            prop_oneof![3 => Just(i), 1 => word()],
            word(),
            word(),
            word(),
        ),
        (float(), float()),
        prop_oneof![3 => Just(quality::GOOD), 1 => any::<u32>()],
        any::<u32>(),
    )
        .prop_map(
            |((seq, k, t_sched_ns, t_pub_ns, cmd_arrival_ns), (y, u_applied), quality, flags)| {
                SensorSample {
                    seq,
                    k,
                    t_sched_ns,
                    t_pub_ns,
                    cmd_arrival_ns,
                    y,
                    u_applied,
                    quality,
                    flags,
                }
            },
        )
}

fn setpoint() -> impl Strategy<Value = Setpoint> {
    (
        word(),
        word(),
        float(),
        prop_oneof![3 => 0u64..3, 1 => any::<u64>()],
    )
        .prop_map(|(seq, t_ns, value, hold)| Setpoint {
            seq,
            t_ns,
            value,
            hold,
        })
}

/// Up to 6 wake-ups of up to 8 samples and 3 setpoints each, and up to 64 offered commands.
fn feed() -> impl Strategy<Value = Feed> {
    (
        prop::collection::vec(
            (0u64..8).prop_flat_map(|n| {
                (
                    (0..n).map(sensor).collect::<Vec<_>>(),
                    prop::collection::vec(setpoint(), 0..3),
                )
            }),
            1..6,
        ),
        prop::collection::vec(prop::option::weighted(0.8, float()), 0..64),
    )
        .prop_map(|(wakes, offered)| {
            let (mut batches, mut setpoints) = (Vec::new(), Vec::new());
            let mut base = 0;
            for (mut b, s) in wakes {
                // Ticks go on from one wake-up to the next.
                for x in &mut b {
                    if x.k < 8 {
                        x.k += base;
                    }
                }
                base += b.len() as u64;
                batches.push(b);
                setpoints.push(s);
            }
            Feed {
                batches,
                setpoints,
                offered,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn any_received_sample_is_used_or_refused_and_counted(f in feed()) {
        check(f);
    }
}

#[test]
fn a_burst_of_bad_samples_is_held_and_counted() {
    // A fixed case: every sample bad in a different way, then good ones.
    let bad = [
        (quality::GOOD, f64::NAN),
        (quality::GOOD, f64::INFINITY),
        (quality::BAD_READ, 0.5),
        (quality::OUT_OF_RANGE, 0.5),
        (u32::MAX, 0.5),
    ];
    let mut batch: Vec<SensorSample> = bad
        .iter()
        .enumerate()
        .map(|(k, &(q, y))| SensorSample {
            seq: k as u64,
            k: k as u64,
            y,
            quality: q,
            ..Default::default()
        })
        .collect();
    batch.push(SensorSample {
        seq: 5,
        k: 5,
        y: 0.5,
        ..Default::default()
    });
    check(Feed {
        batches: vec![batch],
        setpoints: vec![vec![Setpoint {
            value: f64::NAN,
            ..Default::default()
        }]],
        offered: vec![Some(f64::NAN), Some(1e300), None, Some(-f64::INFINITY)],
    });
}
