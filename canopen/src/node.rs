//! [`NodeId`]: a CANopen node id, 1..=127 by construction.
//!
//! The master, its SDO client and the simulated drive take a [`NodeId`] wherever a node is
//! addressed, so a 0 (the NMT broadcast) or a value past 127 cannot reach them. The codec's
//! frame classifier still reports the raw 7-bit field of a received COB-ID (any frame can arrive,
//! node 0 included); [`NodeId::new`] is the one check between the two.

use std::fmt;

use thiserror::Error;

/// A CANopen node id in 1..=127.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct NodeId(u8);

/// A number that is not a CANopen node id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("node id {0} is outside 1..=127")]
pub struct BadNodeId(pub u8);

impl NodeId {
    /// The lowest node id, 1.
    pub const MIN: NodeId = NodeId(1);
    /// The highest node id, 127.
    pub const MAX: NodeId = NodeId(127);

    /// `id` as a node id, or [`BadNodeId`] for 0 or a value above 127.
    pub const fn new(id: u8) -> Result<NodeId, BadNodeId> {
        if id >= 1 && id <= 127 {
            Ok(NodeId(id))
        } else {
            Err(BadNodeId(id))
        }
    }

    /// A node id for a constant: `const SPOOL: NodeId = NodeId::new_const(1);`. Used in a
    /// `const` item, an id outside 1..=127 is a compile error; never call it on input (use
    /// [`NodeId::new`]).
    pub const fn new_const(id: u8) -> NodeId {
        match NodeId::new(id) {
            Ok(n) => n,
            Err(_) => panic!("a CANopen node id is 1..=127"),
        }
    }

    /// The id as a number (the 7-bit field of a COB-ID).
    pub const fn get(self) -> u8 {
        self.0
    }

    /// Every node id, 1 to 127 in order (a bus scan).
    pub fn all() -> impl Iterator<Item = NodeId> {
        (1..=127).map(NodeId)
    }
}

impl fmt::Display for NodeId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl From<NodeId> for u8 {
    fn from(n: NodeId) -> u8 {
        n.0
    }
}

impl From<NodeId> for u16 {
    fn from(n: NodeId) -> u16 {
        u16::from(n.0)
    }
}

impl TryFrom<u8> for NodeId {
    type Error = BadNodeId;
    fn try_from(id: u8) -> Result<NodeId, BadNodeId> {
        NodeId::new(id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_1_to_127_are_node_ids() {
        assert_eq!(NodeId::new(0), Err(BadNodeId(0)));
        assert_eq!(NodeId::new(128), Err(BadNodeId(128)));
        assert_eq!(NodeId::new(255), Err(BadNodeId(255)));
        assert_eq!(NodeId::new(1).map(NodeId::get), Ok(1));
        assert_eq!(NodeId::new(127), Ok(NodeId::MAX));
        assert_eq!(NodeId::all().count(), 127);
        assert_eq!(NodeId::all().next(), Some(NodeId::MIN));
        const FIVE: NodeId = NodeId::new_const(5);
        assert_eq!(FIVE.to_string(), "5");
        assert_eq!(BadNodeId(0).to_string(), "node id 0 is outside 1..=127");
    }
}
