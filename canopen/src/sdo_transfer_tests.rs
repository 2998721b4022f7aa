//! SDO client transfers against scripted servers: exact bytes on the wire (CiA 301 §7.2.4.3),
//! aborts, and a property test against a small segmented server written here byte by byte.

use super::*;
use proptest::prelude::*;

const NODE: NodeId = NodeId::new_const(5);

fn resp(bytes: [u8; 8]) -> CanFrame {
    CanFrame::standard(0x585, &bytes)
}

fn req(bytes: [u8; 8]) -> CanFrame {
    CanFrame::standard(0x605, &bytes)
}

/// Feeds `answer` and checks that exactly `expect` was sent back.
fn step(t: &mut SdoTransfer, answer: [u8; 8], expect: &[[u8; 8]]) -> SdoProgress {
    let mut out = Vec::new();
    let p = t.on_frame(&resp(answer), &mut out);
    let want: Vec<CanFrame> = expect.iter().map(|b| req(*b)).collect();
    assert_eq!(out, want, "after answer {answer:02X?}");
    p
}

#[test]
fn three_segment_upload_bytes() {
    // 0x1008 device name "SM23165MT CANopen": 17 bytes = segments of 7, 7 and 3.
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    assert_eq!(t.initiate_frame(), req([0x40, 0x08, 0x10, 0, 0, 0, 0, 0]));
    let p = step(
        &mut t,
        [0x41, 0x08, 0x10, 0, 17, 0, 0, 0],
        &[[0x60, 0, 0, 0, 0, 0, 0, 0]],
    );
    assert_eq!(p, SdoProgress::Continue);
    let p = step(
        &mut t,
        [0x00, b'S', b'M', b'2', b'3', b'1', b'6', b'5'],
        &[[0x70, 0, 0, 0, 0, 0, 0, 0]],
    );
    assert_eq!(p, SdoProgress::Continue);
    step(
        &mut t,
        [0x10, b'M', b'T', b' ', b'C', b'A', b'N', b'o'],
        &[[0x60, 0, 0, 0, 0, 0, 0, 0]],
    );
    // Last segment: toggle 0, n = 4 unused bytes, c = 1 → 0x09.
    let p = step(&mut t, [0x09, b'p', b'e', b'n', 0, 0, 0, 0], &[]);
    let SdoProgress::Done(Ok(v)) = p else {
        panic!("{p:?}")
    };
    assert_eq!(v.to_text(), "SM23165MT CANopen");
    assert_eq!(v.len(), 17);
    // Finished: anything further is unrelated.
    assert_eq!(
        step(&mut t, [0x00, 1, 2, 3, 4, 5, 6, 7], &[]),
        SdoProgress::Unrelated
    );
}

#[test]
fn two_segment_download_bytes() {
    let mut t = SdoTransfer::write(NODE, 0x2100, 0, b"0123456789").unwrap();
    // Initiate, not expedited, size indicated: 0x21, size 10.
    assert_eq!(t.initiate_frame(), req([0x21, 0x00, 0x21, 0, 10, 0, 0, 0]));
    step(
        &mut t,
        [0x60, 0x00, 0x21, 0, 0, 0, 0, 0],
        &[[0x00, b'0', b'1', b'2', b'3', b'4', b'5', b'6']],
    );
    // Segment 2: toggle 1, n = 4 unused, c = 1 → 0x19.
    step(
        &mut t,
        [0x20, 0, 0, 0, 0, 0, 0, 0],
        &[[0x19, b'7', b'8', b'9', 0, 0, 0, 0]],
    );
    let p = step(&mut t, [0x30, 0, 0, 0, 0, 0, 0, 0], &[]);
    assert_eq!(p, SdoProgress::Done(Ok(SdoValue::default())));
}

#[test]
fn expedited_when_short() {
    let mut t = SdoTransfer::write(NODE, 0x6040, 0, &[0x0F, 0]).unwrap();
    assert_eq!(
        t.initiate_frame(),
        req([0x2B, 0x40, 0x60, 0, 0x0F, 0, 0, 0])
    );
    let p = step(&mut t, [0x60, 0x40, 0x60, 0, 0, 0, 0, 0], &[]);
    assert_eq!(p, SdoProgress::Done(Ok(SdoValue::default())));
    let mut r = SdoTransfer::read(NODE, 0x6041, 0);
    let SdoProgress::Done(Ok(v)) = step(&mut r, [0x4B, 0x41, 0x60, 0, 0x37, 0x02, 0, 0], &[])
    else {
        panic!()
    };
    assert_eq!((v.as_u32(), v.len()), (0x0237, 2));
    assert!(SdoTransfer::write(NODE, 1, 0, &[]).is_none());
    assert!(SdoTransfer::write(NODE, 1, 0, &[0; SDO_MAX_VALUE_LEN + 1]).is_none());
    assert!(SdoTransfer::write(NODE, 1, 0, &[0; SDO_MAX_VALUE_LEN]).is_some());
}

#[test]
fn toggle_error_aborts_with_0x05030000() {
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    step(
        &mut t,
        [0x41, 0x08, 0x10, 0, 20, 0, 0, 0],
        &[[0x60, 0, 0, 0, 0, 0, 0, 0]],
    );
    step(
        &mut t,
        [0x00, 1, 2, 3, 4, 5, 6, 7],
        &[[0x70, 0, 0, 0, 0, 0, 0, 0]],
    );
    // The server repeats toggle 0.
    let p = step(
        &mut t,
        [0x00, 1, 2, 3, 4, 5, 6, 7],
        &[[0x80, 0x08, 0x10, 0, 0x00, 0x00, 0x03, 0x05]],
    );
    assert_eq!(
        p,
        SdoProgress::Done(Err(SdoError::ClientAbort(codec::ABORT_TOGGLE)))
    );
    // Download: the segment confirmation carries the wrong toggle.
    let mut w = SdoTransfer::write(NODE, 0x2100, 0, b"0123456789").unwrap();
    step(
        &mut w,
        [0x60, 0x00, 0x21, 0, 0, 0, 0, 0],
        &[[0x00, b'0', b'1', b'2', b'3', b'4', b'5', b'6']],
    );
    let p = step(
        &mut w,
        [0x30, 0, 0, 0, 0, 0, 0, 0],
        &[[0x80, 0x00, 0x21, 0, 0x00, 0x00, 0x03, 0x05]],
    );
    assert_eq!(
        p,
        SdoProgress::Done(Err(SdoError::ClientAbort(codec::ABORT_TOGGLE)))
    );
}

#[test]
fn unexpected_command_aborts_with_0x05040001() {
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    step(
        &mut t,
        [0x41, 0x08, 0x10, 0, 20, 0, 0, 0],
        &[[0x60, 0, 0, 0, 0, 0, 0, 0]],
    );
    // A download confirmation in the middle of an upload.
    let p = step(
        &mut t,
        [0x60, 0x08, 0x10, 0, 0, 0, 0, 0],
        &[[0x80, 0x08, 0x10, 0, 0x01, 0x00, 0x04, 0x05]],
    );
    assert_eq!(
        p,
        SdoProgress::Done(Err(SdoError::ClientAbort(codec::ABORT_BAD_COMMAND)))
    );
    // A segment before any initiate answer; a block command; command specifier 7.
    for bad in [
        [0x00, 1, 2, 3, 4, 5, 6, 7],
        [0xC4, 0x08, 0x10, 0, 0, 0, 0, 0],
        [0xE0, 0x08, 0x10, 0, 0, 0, 0, 0],
    ] {
        let mut t = SdoTransfer::read(NODE, 0x1008, 0);
        let p = step(
            &mut t,
            bad,
            &[[0x80, 0x08, 0x10, 0, 0x01, 0x00, 0x04, 0x05]],
        );
        assert_eq!(
            p,
            SdoProgress::Done(Err(SdoError::ClientAbort(codec::ABORT_BAD_COMMAND)))
        );
    }
    // An expedited upload answer to a write.
    let mut w = SdoTransfer::write(NODE, 0x6040, 0, &[6, 0]).unwrap();
    let p = step(
        &mut w,
        [0x4B, 0x40, 0x60, 0, 0, 0, 0, 0],
        &[[0x80, 0x40, 0x60, 0, 0x01, 0x00, 0x04, 0x05]],
    );
    assert!(matches!(
        p,
        SdoProgress::Done(Err(SdoError::ClientAbort(_)))
    ));
}

#[test]
fn server_abort_mid_transfer() {
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    step(
        &mut t,
        [0x41, 0x08, 0x10, 0, 20, 0, 0, 0],
        &[[0x60, 0, 0, 0, 0, 0, 0, 0]],
    );
    // 0x08000000 general error, sent with no index as some servers do.
    let p = step(&mut t, [0x80, 0, 0, 0, 0, 0, 0, 0x08], &[]);
    assert_eq!(
        p,
        SdoProgress::Done(Err(SdoError::Aborted(AbortCode(0x0800_0000))))
    );
    // Abort on the last download segment (read-only object, as python-canopen does).
    let mut w = SdoTransfer::write(NODE, 0x1008, 0, b"new name").unwrap();
    step(
        &mut w,
        [0x60, 0x08, 0x10, 0, 0, 0, 0, 0],
        &[[0x00, b'n', b'e', b'w', b' ', b'n', b'a', b'm']],
    );
    step(
        &mut w,
        [0x20, 0, 0, 0, 0, 0, 0, 0],
        &[[0x1D, b'e', 0, 0, 0, 0, 0, 0]],
    );
    let p = step(&mut w, [0x80, 0x08, 0x10, 0, 0x02, 0x00, 0x01, 0x06], &[]);
    assert_eq!(
        p,
        SdoProgress::Done(Err(SdoError::Aborted(AbortCode(0x0601_0002))))
    );
}

#[test]
fn sizes_are_checked() {
    // Indicated 300 bytes: longer than the buffer.
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    let p = step(
        &mut t,
        [0x41, 0x08, 0x10, 0, 0x2C, 0x01, 0, 0],
        &[[0x80, 0x08, 0x10, 0, 0x05, 0x00, 0x04, 0x05]],
    );
    assert_eq!(
        p,
        SdoProgress::Done(Err(SdoError::ClientAbort(codec::ABORT_OUT_OF_MEMORY)))
    );
    // Indicated 10, the last segment arrives after 7.
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    step(
        &mut t,
        [0x41, 0x08, 0x10, 0, 10, 0, 0, 0],
        &[[0x60, 0, 0, 0, 0, 0, 0, 0]],
    );
    let p = step(
        &mut t,
        [0x01, 1, 2, 3, 4, 5, 6, 7],
        &[[0x80, 0x08, 0x10, 0, 0x10, 0x00, 0x07, 0x06]],
    );
    assert_eq!(
        p,
        SdoProgress::Done(Err(SdoError::ClientAbort(codec::ABORT_LENGTH_MISMATCH)))
    );
    // Size not indicated (0x40): accepted up to the buffer.
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    step(
        &mut t,
        [0x40, 0x08, 0x10, 0, 0, 0, 0, 0],
        &[[0x60, 0, 0, 0, 0, 0, 0, 0]],
    );
    let p = step(&mut t, [0x0B, b'a', b'b', 0, 0, 0, 0, 0], &[]);
    let SdoProgress::Done(Ok(v)) = p else {
        panic!("{p:?}")
    };
    assert_eq!(v.as_bytes(), b"ab");
}

#[test]
fn unrelated_and_malformed_answers() {
    let mut t = SdoTransfer::read(NODE, 0x1008, 0);
    assert_eq!(
        step(&mut t, [0x80, 0x00, 0x10, 0, 0, 0, 2, 6], &[]),
        SdoProgress::Unrelated,
        "an abort about 0x1000"
    );
    let mut out = Vec::new();
    let short = CanFrame::standard(0x585, &[0x41, 0x08]);
    assert_eq!(t.on_frame(&short, &mut out), SdoProgress::Malformed);
    assert!(out.is_empty());
    assert_eq!(
        t.timeout_frame(),
        req([0x80, 0x08, 0x10, 0, 0x00, 0x00, 0x04, 0x05])
    );
}

#[test]
fn value_accessors() {
    let v = SdoValue::from_bytes(&[0xFE, 0xFF]).unwrap();
    assert_eq!((v.as_u32(), v.as_i32(), v.len()), (0xFFFE, -2, 2));
    let s = SdoValue::from_bytes(b"rev B\0\0").unwrap();
    assert_eq!(s.to_text(), "rev B");
    assert!(SdoValue::default().is_empty());
    assert!(SdoValue::from_bytes(&[0; SDO_MAX_VALUE_LEN + 1]).is_none());
}

/// A segmented SDO server for one object, written from CiA 301 byte layouts (not with the
/// codec): expedited up to 4 bytes, segmented above, toggle checked.
#[derive(Default)]
struct ByteServer {
    stored: Vec<u8>,
    upload: Option<(Vec<u8>, u8)>,
    download: Option<(Vec<u8>, u8)>,
}

impl ByteServer {
    fn answer(&mut self, d: &[u8]) -> [u8; 8] {
        let mut a = [0u8; 8];
        a[1..4].copy_from_slice(&d[1..4]);
        match d[0] >> 5 {
            2 if self.stored.len() <= 4 => {
                let n = self.stored.len() as u8;
                a[0] = 0x43 | ((4 - n) << 2);
                a[4..4 + self.stored.len()].copy_from_slice(&self.stored);
            }
            2 => {
                a[0] = 0x41;
                a[4..].copy_from_slice(&(self.stored.len() as u32).to_le_bytes());
                self.upload = Some((self.stored.clone(), 0));
            }
            3 => {
                let (rest, toggle) = self.upload.as_mut().unwrap();
                assert_eq!(d[0] & 0x10, *toggle, "client toggle");
                let n = rest.len().min(7);
                let chunk: Vec<u8> = rest.drain(..n).collect();
                a = [0; 8];
                a[0] = *toggle | (((7 - n) as u8) << 1) | u8::from(rest.is_empty());
                a[1..1 + n].copy_from_slice(&chunk);
                *toggle ^= 0x10;
            }
            1 if d[0] & 0x02 != 0 => {
                let n = 4 - usize::from((d[0] >> 2) & 3);
                self.stored = d[4..4 + n].to_vec();
                a[0] = 0x60;
            }
            1 => {
                assert_eq!(d[0] & 0x01, 1, "size indicated");
                self.download = Some((Vec::new(), 0));
                a[0] = 0x60;
            }
            0 => {
                let (buf, toggle) = self.download.as_mut().unwrap();
                assert_eq!(d[0] & 0x10, *toggle, "client toggle");
                let n = 7 - usize::from((d[0] >> 1) & 7);
                buf.extend_from_slice(&d[1..1 + n]);
                a = [0; 8];
                a[0] = 0x20 | *toggle;
                *toggle ^= 0x10;
                if d[0] & 1 != 0 {
                    self.stored = std::mem::take(buf);
                }
            }
            _ => panic!("unexpected request {d:02X?}"),
        }
        a
    }
}

fn run(t: &mut SdoTransfer, server: &mut ByteServer) -> Result<SdoValue, SdoError> {
    let mut pending = vec![t.initiate_frame()];
    for _ in 0..100 {
        let f = pending.pop().expect("a request to answer");
        let a = server.answer(f.data());
        if let SdoProgress::Done(r) = t.on_frame(&resp(a), &mut pending) {
            assert!(pending.is_empty());
            return r;
        }
    }
    panic!("transfer did not finish");
}

proptest! {
    #[test]
    fn write_then_read_round_trips(value in proptest::collection::vec(any::<u8>(), 1..=SDO_MAX_VALUE_LEN)) {
        let mut server = ByteServer::default();
        let mut w = SdoTransfer::write(NODE, 0x2100, 0, &value).unwrap();
        prop_assert_eq!(run(&mut w, &mut server), Ok(SdoValue::default()));
        prop_assert_eq!(&server.stored, &value);
        let mut r = SdoTransfer::read(NODE, 0x2100, 0);
        let got = run(&mut r, &mut server).unwrap();
        prop_assert_eq!(got.as_bytes(), &value[..]);
    }

    #[test]
    fn random_answers_never_panic(
        write in any::<bool>(),
        len in 1usize..40,
        answers in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..=8), 0..40),
    ) {
        let value = vec![0xA5; len];
        let mut t = if write {
            SdoTransfer::write(NODE, 0x1008, 0, &value).unwrap()
        } else {
            SdoTransfer::read(NODE, 0x1008, 0)
        };
        let mut out = Vec::new();
        let mut done = false;
        for a in answers {
            let p = t.on_frame(&CanFrame::standard(0x585, &a), &mut out);
            if done {
                prop_assert_eq!(p, SdoProgress::Unrelated);
            }
            if let SdoProgress::Done(Ok(v)) = p {
                prop_assert!(v.len() <= SDO_MAX_VALUE_LEN);
            }
            done |= matches!(p, SdoProgress::Done(_));
            prop_assert!(out.len() <= 40);
        }
    }
}
