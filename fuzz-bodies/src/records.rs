//! The run records a user can hand back to the tools: `trajectory.csv` (`hil identify`),
//! `samples.bin` (`hil replay`, the chaos soak's recovery times) and MCAP files (`hil
//! replay FILE.mcap`).

use hil_common::trajectory::{TrajectoryRow, read_csv, write_csv};
use hil_monitor::{Record, RecordReader, RecordWriter};

/// `trajectory.csv`: parse; an accepted file written back and read again gives the same
/// rows, bit for bit, but for the sign and payload of a NaN: CSV spells every NaN `NaN`
/// (`-NaN` is read as a NaN and written back as `NaN`), so a NaN must come back as a NaN.
pub fn trajectory(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(rows) = read_csv(text) else {
        return;
    };
    let mut out = Vec::new();
    write_csv(&mut out, &rows).expect("writing to memory");
    let again = read_csv(std::str::from_utf8(&out).expect("the writer writes UTF-8"))
        .unwrap_or_else(|e| panic!("the written trajectory is refused: {e}"));
    let bits = |r: &[TrajectoryRow]| -> Vec<[u64; 5]> {
        r.iter()
            .map(|r| [r.t, r.y_r, r.y, r.u, r.du].map(canonical_bits))
            .collect()
    };
    assert_eq!(bits(&rows), bits(&again), "the round trip changed rows");
}

/// The bits of `v`, with every NaN as the one NaN that `f64::NAN` is.
fn canonical_bits(v: f64) -> u64 {
    if v.is_nan() { f64::NAN } else { v }.to_bits()
}

/// `samples.bin`: read every record up to the first error (never a panic, never an
/// allocation beyond the record-length limit); the records read, written and read again
/// are the same records, and writing them twice gives the same bytes.
pub fn samples_bin(data: &[u8]) {
    let Ok(reader) = RecordReader::new(data) else {
        return;
    };
    let records: Vec<Record> = reader.map_while(Result::ok).collect();
    let first = write(&records);
    let again: Vec<Record> = RecordReader::new(&first[..])
        .expect("the writer writes the magic")
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("the written records are refused: {e}"));
    assert_eq!(again.len(), records.len(), "records lost in the round trip");
    assert_eq!(write(&again), first, "the round trip changed a record");
}

/// An MCAP file: read every message up to the first error (never a panic); the records
/// read, written as MCAP again and read back are the same messages (as JSON: a NaN is
/// `null`) with the same receive times.
pub fn mcap(data: &[u8]) {
    use hil_monitor::mcap_export::{McapSink, message_of};
    use hil_monitor::mcap_import::records;
    let Ok(it) = records(data) else {
        return;
    };
    let read: Vec<Record> = it.map_while(Result::ok).collect();
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut sink = McapSink::new(&mut buf).expect("writing to memory");
    for r in &read {
        sink.write(r)
            .unwrap_or_else(|e| panic!("a record read back cannot be written: {e}"));
    }
    sink.finish(std::path::Path::new("/nonexistent"), Default::default())
        .expect("writing to memory");
    let bytes = buf.into_inner();
    let again: Vec<Record> = records(&bytes)
        .expect("the writer writes the magic")
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("the written MCAP is refused: {e}"));
    assert_eq!(again.len(), read.len(), "messages lost in the round trip");
    for (a, b) in read.iter().zip(&again) {
        assert_eq!(a.t_recv_ns, b.t_recv_ns, "receive time changed");
        assert_eq!(
            message_of(&a.sample).expect("JSON"),
            message_of(&b.sample).expect("JSON"),
            "the round trip changed a message"
        );
    }
}

fn write(records: &[Record]) -> Vec<u8> {
    let mut w = RecordWriter::new(Vec::new()).expect("writing to memory");
    for r in records {
        w.write(r).expect("writing to memory");
    }
    w.into_inner().expect("writing to memory")
}
