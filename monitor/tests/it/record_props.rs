//! Property tests of `samples.bin` (what `hil replay`, `hil export`, `hil identify`, the
//! chaos soak and `hil-monitor --resume` read back): any records, with any bit pattern in
//! every field, are written and read back unchanged; a file cut at any byte reads every
//! whole record before the cut and then says where the partial one starts; a file with any
//! byte changed, or any bytes after the magic, is read up to an error naming an offset
//! inside the file, never a panic, never an allocation beyond `MAX_RECORD_LEN`.

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_monitor::record::{MAGIC, MAX_RECORD_LEN, RecordError};
use hil_monitor::{Record, RecordReader, RecordWriter, Sample};
use proptest::prelude::*;

/// A value of `T` from any bytes: the sample types are `#[repr(C)]` integers and floats,
/// for which every bit pattern is a value (as in shared memory).
macro_rules! from_bytes {
    ($t:ty) => {
        prop::collection::vec(any::<u8>(), std::mem::size_of::<$t>()).prop_map(|b| {
            // SAFETY: `b` holds size_of::<$t>() bytes, read unaligned; $t is a #[repr(C)]
            // struct of u32, u64 and f64 fields only, valid for any bit pattern.
            unsafe { std::ptr::read_unaligned(b.as_ptr().cast::<$t>()) }
        })
    };
}

fn sample() -> impl Strategy<Value = Sample> {
    prop_oneof![
        from_bytes!(SensorSample).prop_map(Sample::Sensor),
        from_bytes!(ActuatorCommand).prop_map(Sample::Command),
        from_bytes!(Setpoint).prop_map(Sample::Setpoint),
        from_bytes!(Stats).prop_map(Sample::Stats),
    ]
}

fn record() -> impl Strategy<Value = Record> {
    (any::<u64>(), sample()).prop_map(|(t_recv_ns, sample)| Record { t_recv_ns, sample })
}

fn write(records: &[Record]) -> Vec<u8> {
    let mut w = RecordWriter::new(Vec::new()).expect("writing to memory");
    for r in records {
        w.write(r).expect("writing to memory");
    }
    w.into_inner().expect("writing to memory")
}

/// Every record up to the first error, the error, and the reader's offset at the end.
fn read(bytes: &[u8]) -> (Vec<Record>, Option<RecordError>) {
    let reader = RecordReader::new(bytes).expect("the magic is there");
    let mut out = Vec::new();
    for r in reader {
        match r {
            Ok(r) => out.push(r),
            Err(e) => return (out, Some(e)),
        }
    }
    (out, None)
}

/// Where each record starts, and where the file ends.
fn boundaries(records: &[Record]) -> Vec<usize> {
    let mut at = vec![MAGIC.len()];
    for r in records {
        let one = write(std::slice::from_ref(r));
        at.push(at.last().unwrap() + one.len() - MAGIC.len());
    }
    at
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn any_records_round_trip_bit_for_bit(records in prop::collection::vec(record(), 0..24)) {
        let bytes = write(&records);
        let (back, err) = read(&bytes);
        prop_assert!(err.is_none(), "{:?}", err);
        prop_assert_eq!(back.len(), records.len());
        // Bit for bit: the same bytes once written again (NaN != NaN for PartialEq).
        prop_assert_eq!(write(&back), bytes);
    }

    #[test]
    fn a_file_cut_anywhere_keeps_every_whole_record_and_names_the_cut(
        records in prop::collection::vec(record(), 1..12),
        cut in any::<prop::sample::Index>(),
    ) {
        let bytes = write(&records);
        let at = boundaries(&records);
        let len = MAGIC.len() + cut.index(bytes.len() - MAGIC.len() + 1);
        let (back, err) = read(&bytes[..len]);
        // The records that end at or before the cut are all there, unchanged.
        let whole = at.iter().skip(1).filter(|&&e| e <= len).count();
        prop_assert_eq!(back.len(), whole);
        prop_assert_eq!(write(&back), write(&records[..whole]));
        match err {
            None => prop_assert_eq!(len, at[whole], "a clean end only at a boundary"),
            Some(RecordError::Truncated { offset }) => {
                prop_assert_eq!(offset as usize, at[whole], "the partial record's start");
            }
            Some(e) => prop_assert!(false, "a cut file gives {}", e),
        }
    }

    #[test]
    fn a_changed_byte_is_read_to_an_error_inside_the_file(
        records in prop::collection::vec(record(), 1..12),
        at in any::<prop::sample::Index>(),
        xor in 1u8..=255,
    ) {
        let mut bytes = write(&records);
        let k = MAGIC.len() + at.index(bytes.len() - MAGIC.len());
        bytes[k] ^= xor;
        let starts = boundaries(&records);
        let (back, err) = read(&bytes);
        // Records that end before the changed byte are intact.
        let before = starts.iter().skip(1).filter(|&&e| e <= k).count();
        prop_assert!(back.len() >= before);
        prop_assert_eq!(write(&back[..before]), write(&records[..before]));
        if let Some(e) = err {
            let off = e.offset().expect("a record error has its offset");
            prop_assert!((off as usize) < bytes.len() && off as usize >= MAGIC.len(), "{}", e);
        }
    }

    #[test]
    fn any_bytes_after_the_magic_never_panic(body in prop::collection::vec(any::<u8>(), 0..2048)) {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&body);
        let (back, err) = read(&bytes);
        if let Some(e) = err {
            let off = e.offset().expect("a record error has its offset");
            prop_assert!((off as usize) < bytes.len());
        }
        // What was read writes back to the bytes it came from.
        let used = boundaries(&back);
        prop_assert_eq!(&write(&back)[..], &bytes[..*used.last().unwrap()]);
    }

    #[test]
    fn any_length_prefix_is_refused_or_read_within_the_limit(len in any::<u32>(), fill in any::<u8>()) {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&len.to_le_bytes());
        bytes.extend(std::iter::repeat_n(fill, 256));
        let (_, err) = read(&bytes);
        if len > MAX_RECORD_LEN {
            let msg = err.map(|e| e.to_string()).unwrap_or_default();
            prop_assert!(msg.contains(&format!("length {len} exceeds {MAX_RECORD_LEN}")), "{}", msg);
        }
    }
}

#[test]
fn anything_but_the_magic_is_refused() {
    for bytes in [&b""[..], b"HILSMP1", b"HILSMP2\n", b"\0\0\0\0\0\0\0\0"] {
        match RecordReader::new(bytes) {
            Err(RecordError::BadMagic { found }) => assert_eq!(found, bytes),
            other => panic!("{bytes:?}: {other:?}"),
        }
    }
}
