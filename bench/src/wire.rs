//! The sample types as bytes, for the socket transports (UDP, Unix datagram).
//!
//! [`SensorSample`] and [`ActuatorCommand`] are `#[repr(C)]` structs of `u64`, `f64` and
//! `u32` fields without padding (64 and 72 bytes, checked below), so their bytes are their
//! wire format on one host: a socket carries exactly what shared memory carries, with no
//! serializer in the measured path.

use hil_common::samples::{ActuatorCommand, SensorSample};

/// A sample type whose every byte is a field byte and whose every bit pattern is valid.
///
/// # Safety
/// Implement only for `#[repr(C)]` types of integer and float fields without padding.
pub unsafe trait Plain: Copy + Default {}

// SAFETY: repr(C), u64/f64/u32 fields only, no padding (sizes asserted below).
unsafe impl Plain for SensorSample {}
// SAFETY: as above.
unsafe impl Plain for ActuatorCommand {}

const _: () = assert!(std::mem::size_of::<SensorSample>() == 5 * 8 + 2 * 8 + 2 * 4);
const _: () = assert!(std::mem::size_of::<ActuatorCommand>() == 5 * 8 + 3 * 8 + 2 * 4);

/// Largest wire size of a [`Plain`] sample of this module, bytes.
pub const MAX_WIRE: usize = 128;

/// The bytes of `v`.
pub fn as_bytes<T: Plain>(v: &T) -> &[u8] {
    // SAFETY: T is Plain (no padding), so all size_of::<T>() bytes are initialized.
    unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

/// The sample in `b`, if `b` has exactly its size.
pub fn from_bytes<T: Plain>(b: &[u8]) -> Option<T> {
    (b.len() == std::mem::size_of::<T>())
        // SAFETY: length checked; every bit pattern is a valid T (Plain); unaligned read.
        .then(|| unsafe { std::ptr::read_unaligned(b.as_ptr().cast::<T>()) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_round_trip_as_bytes() {
        let s = SensorSample {
            k: 42,
            y: 1.25,
            flags: 2,
            ..Default::default()
        };
        assert_eq!(from_bytes::<SensorSample>(as_bytes(&s)), Some(s));
        assert_eq!(from_bytes::<ActuatorCommand>(as_bytes(&s)), None);
        assert!(std::mem::size_of::<ActuatorCommand>() <= MAX_WIRE);
    }
}
