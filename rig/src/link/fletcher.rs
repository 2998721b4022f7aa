//! The 8-bit Fletcher checksum used by UBX (u-blox) and MIP (MicroStrain).
//!
//! Both protocols run two 8-bit accumulators over a byte range: `a += byte; b += a` (mod 256), and
//! send `a` then `b`. UBX covers class, id, length and payload (not the sync bytes); MIP covers the
//! whole packet from the first sync byte to the end of the payload.

/// The two checksum bytes `[a, b]` over `bytes`.
pub fn fletcher8(bytes: &[u8]) -> [u8; 2] {
    let (mut a, mut b) = (0u8, 0u8);
    for &byte in bytes {
        a = a.wrapping_add(byte);
        b = b.wrapping_add(a);
    }
    [a, b]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_value_ubx_poll() {
        // UBX-MON-VER poll: B5 62 0A 04 00 00, checksum 0E 34 (u-blox protocol description).
        assert_eq!(fletcher8(&[0x0A, 0x04, 0x00, 0x00]), [0x0E, 0x34]);
    }

    #[test]
    fn empty_is_zero() {
        assert_eq!(fletcher8(&[]), [0, 0]);
    }
}
