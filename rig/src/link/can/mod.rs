//! CAN links: the [`CanBus`] trait, its three backends and the CANopen driver that runs
//! [`canopen::Master`] over a bus.
//!
//! | module | what |
//! |---|---|
//! | [`slcan`] | the SLCAN (Lawicel ASCII) line codec: pure, streaming, resynchronising |
//! | [`slcan_adapter`] | [`slcan_adapter::SlcanAdapter`]: the adapter (device) side, for simulated buses |
//! | [`slcan_bus`] | [`SlcanBus`]: the host side of an SLCAN adapter over a serial port |
//! | [`socketcan_bus`] | [`SocketCanBus`]: Linux SocketCAN (`can0`, `vcan0`) |
//! | [`memory`] | [`MemoryBus`]: a connected pair of in-process buses for tests |
//! | [`config`] | the `[can]` table of a devices file → [`canopen::MasterConfig`] |
//! | [`driver`] | [`CanopenDriver`]: the master over a bus on the wall clock; blocking SDO helpers |
//!
//! Frames ([`CanFrame`]) come from `canopen`; they carry no timestamp: the driver stamps them
//! with its monotonic clock on receipt.

pub mod config;
pub mod driver;
pub mod memory;
pub mod slcan;
pub mod slcan_adapter;
pub mod slcan_bus;
pub mod socketcan_bus;

use std::time::Duration;

pub use canopen::{CanFrame, CanId};
pub use driver::CanopenDriver;
pub use memory::MemoryBus;
pub use slcan_bus::SlcanBus;
pub use socketcan_bus::SocketCanBus;

/// A CAN bus: send a frame, receive one with a timeout.
pub trait CanBus {
    /// The backend's error (I/O, a closed peer, …).
    type Error: std::error::Error + Send + Sync + 'static;

    /// Queues one frame for transmission.
    fn send(&mut self, frame: &CanFrame) -> Result<(), Self::Error>;

    /// Waits at most `timeout` for a frame; `Ok(None)` when none arrived in time.
    fn receive(&mut self, timeout: Duration) -> Result<Option<CanFrame>, Self::Error>;
}

impl<B: CanBus + ?Sized> CanBus for Box<B> {
    type Error = B::Error;
    fn send(&mut self, frame: &CanFrame) -> Result<(), Self::Error> {
        (**self).send(frame)
    }
    fn receive(&mut self, timeout: Duration) -> Result<Option<CanFrame>, Self::Error> {
        (**self).receive(timeout)
    }
}
