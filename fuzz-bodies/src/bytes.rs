//! Reading typed values from the fuzzer's bytes: every read succeeds, missing bytes read
//! as zero, so every input means something.

/// A cursor over the input.
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    /// A cursor at the start of `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// Whether every byte was read.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The next `N` bytes (zero-padded past the end).
    pub fn array<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0u8; N];
        let n = N.min(self.data.len());
        out[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        out
    }

    /// One byte.
    pub fn u8(&mut self) -> u8 {
        self.array::<1>()[0]
    }

    /// A little-endian u16.
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.array())
    }

    /// A little-endian u32.
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.array())
    }

    /// A little-endian u64.
    pub fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.array())
    }

    /// Any f64 bit pattern (NaN, ±∞, subnormals included).
    pub fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }

    /// An f64 that is usually "reasonable": one byte picks a small integer over 16, a
    /// value in [-4, 4), or any bit pattern; so that the fuzzer reaches the code behind
    /// the validators as well as the validators themselves.
    pub fn number(&mut self) -> f64 {
        match self.u8() % 4 {
            0 => f64::from(self.u8() as i8) / 16.0,
            1 | 2 => f64::from(self.u16()) / 8192.0 - 4.0,
            _ => self.f64(),
        }
    }
}
