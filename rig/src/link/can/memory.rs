//! An in-memory CAN bus: [`MemoryBus::pair`] gives two connected ends; what one sends the other
//! receives, in order. For unit tests of anything that runs over a [`CanBus`].

use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::time::Duration;

use super::{CanBus, CanFrame};

/// One end of an in-memory bus pair.
#[derive(Debug)]
pub struct MemoryBus {
    tx: Sender<CanFrame>,
    rx: Receiver<CanFrame>,
}

/// The other end was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("in-memory CAN bus: the other end is closed")]
pub struct Disconnected;

impl MemoryBus {
    /// Two connected ends.
    pub fn pair() -> (MemoryBus, MemoryBus) {
        let (a_tx, b_rx) = channel();
        let (b_tx, a_rx) = channel();
        (
            MemoryBus { tx: a_tx, rx: a_rx },
            MemoryBus { tx: b_tx, rx: b_rx },
        )
    }
}

impl CanBus for MemoryBus {
    type Error = Disconnected;

    fn send(&mut self, frame: &CanFrame) -> Result<(), Disconnected> {
        self.tx.send(*frame).map_err(|_| Disconnected)
    }

    fn receive(&mut self, timeout: Duration) -> Result<Option<CanFrame>, Disconnected> {
        match self.rx.recv_timeout(timeout) {
            Ok(f) => Ok(Some(f)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => Err(Disconnected),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_delivers_in_order_and_reports_closure() {
        let (mut a, mut b) = MemoryBus::pair();
        a.send(&CanFrame::standard(1, &[1])).unwrap();
        a.send(&CanFrame::standard(2, &[2])).unwrap();
        assert_eq!(
            b.receive(Duration::ZERO).unwrap().unwrap().cob_id(),
            Some(1)
        );
        assert_eq!(
            b.receive(Duration::ZERO).unwrap().unwrap().cob_id(),
            Some(2)
        );
        assert_eq!(b.receive(Duration::from_millis(1)).unwrap(), None);
        drop(a);
        assert_eq!(b.receive(Duration::from_millis(1)), Err(Disconnected));
        assert!(b.send(&CanFrame::standard(3, &[])).is_err());
    }
}
