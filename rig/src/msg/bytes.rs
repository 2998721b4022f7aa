//! The byte primitives of the recording's messages (`rig.replay.v1`, docs/replay.md): a
//! [`Writer`] that appends little-endian fields to a reused buffer and a [`Reader`] that takes
//! them back front to back, refusing a short payload, a flag that is not 0 or 1 and bytes left
//! over with a [`DecodeError`] naming the stream. Floats are IEEE 754 binary64 bit for bit
//! (`f64::to_le_bytes`): NaN payloads and signed zeros come back exactly.

use crate::frame::{Frame, Vector};

/// Why a payload does not decode.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{topic}: {reason}")]
pub struct DecodeError {
    /// The channel.
    pub topic: &'static str,
    /// Why.
    pub reason: String,
}

/// Appends one message's fields (a reused buffer; nothing allocates once it has grown).
#[derive(Debug, Default)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// Empties the buffer, keeping its allocation.
    pub fn clear(&mut self) -> &mut Self {
        self.buf.clear();
        self
    }
    /// The bytes written since the last [`Writer::clear`].
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }
    /// Raw bytes as they are.
    pub fn raw(&mut self, bytes: &[u8]) -> &mut Self {
        self.buf.extend_from_slice(bytes);
        self
    }
    /// A `u64`.
    pub fn u64(&mut self, v: u64) -> &mut Self {
        self.raw(&v.to_le_bytes())
    }
    /// A `u32`.
    pub fn u32(&mut self, v: u32) -> &mut Self {
        self.raw(&v.to_le_bytes())
    }
    /// A `u8`.
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }
    /// An `f64`, bit for bit.
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.raw(&v.to_le_bytes())
    }
    /// An `f64[3]`.
    pub fn f3(&mut self, v: &[f64; 3]) -> &mut Self {
        v.iter().for_each(|x| {
            self.f64(*x);
        });
        self
    }
    /// A frame-tagged vector as its `f64[3]`.
    pub fn vec3<F: Frame>(&mut self, v: Vector<F>) -> &mut Self {
        self.f3(&v.to_array())
    }
    /// A flag as `u8` 0 or 1.
    pub fn flag(&mut self, v: bool) -> &mut Self {
        self.u8(u8::from(v))
    }
}

/// Reads one payload front to back (errors name `topic`).
#[derive(Debug)]
pub struct Reader<'a> {
    topic: &'static str,
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader of `bytes`, a message of the channel `topic`.
    pub fn new(topic: &'static str, bytes: &'a [u8]) -> Self {
        Reader {
            topic,
            bytes,
            at: 0,
        }
    }
    /// An error of this payload.
    pub fn error(&self, reason: impl Into<String>) -> DecodeError {
        DecodeError {
            topic: self.topic,
            reason: reason.into(),
        }
    }
    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else {
            return Err(self.error(format!(
                "payload of {} bytes ends inside the field at byte {} ({n} bytes)",
                self.bytes.len(),
                self.at
            )));
        };
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        let mut a = [0; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    /// A `u64`.
    pub fn u64(&mut self) -> Result<u64, DecodeError> {
        self.array().map(u64::from_le_bytes)
    }
    /// A `u32`.
    pub fn u32(&mut self) -> Result<u32, DecodeError> {
        self.array().map(u32::from_le_bytes)
    }
    /// A `u8`.
    pub fn u8(&mut self) -> Result<u8, DecodeError> {
        self.array::<1>().map(|a| a[0])
    }
    /// A flag: `u8` 0 or 1 (else an error naming `what`).
    pub fn flag(&mut self, what: &str) -> Result<bool, DecodeError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            v => Err(self.error(format!("{what} is {v}, not 0 or 1"))),
        }
    }
    /// An `f64`, bit for bit.
    pub fn f64(&mut self) -> Result<f64, DecodeError> {
        self.array().map(f64::from_le_bytes)
    }
    /// An `f64[3]`.
    pub fn f3(&mut self) -> Result<[f64; 3], DecodeError> {
        Ok([self.f64()?, self.f64()?, self.f64()?])
    }
    /// A frame-tagged vector from its `f64[3]` (as recorded: not checked for finiteness).
    pub fn vec3<F: Frame>(&mut self) -> Result<Vector<F>, DecodeError> {
        self.f3().map(Vector::new)
    }
    /// `value` if the payload has no bytes left, else an error.
    pub fn end<T>(&self, value: T) -> Result<T, DecodeError> {
        if self.at == self.bytes.len() {
            Ok(value)
        } else {
            Err(self.error(format!(
                "payload of {} bytes has {} bytes after its last field",
                self.bytes.len(),
                self.bytes.len() - self.at
            )))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_round_trip_and_a_short_payload_names_the_topic() {
        let mut w = Writer::default();
        w.u64(7)
            .u32(9)
            .u8(3)
            .flag(true)
            .f64(-0.0)
            .f3(&[1.0, 2.0, 3.0]);
        assert_eq!(w.bytes().len(), 8 + 4 + 1 + 1 + 8 + 24);
        let mut r = Reader::new("/rig/x", w.bytes());
        assert_eq!(r.u64(), Ok(7));
        assert_eq!(r.u32(), Ok(9));
        assert_eq!(r.u8(), Ok(3));
        assert_eq!(r.flag("f"), Ok(true));
        assert!(r.f64().is_ok_and(|z| z == 0.0 && z.is_sign_negative()));
        assert_eq!(r.f3(), Ok([1.0, 2.0, 3.0]));
        assert_eq!(r.end(()), Ok(()));
        let e = r.u8().unwrap_err();
        assert_eq!(e.topic, "/rig/x");
        assert!(e.reason.contains("ends inside"), "{e}");
        assert_eq!(w.clear().bytes().len(), 0);
    }
}
