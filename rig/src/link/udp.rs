//! UDP receive helpers for the datagram links (surrogate, NatNet): unicast and IPv4 multicast,
//! with bounded waits. Blocking `std::net` sockets: the receiving threads own them.

use std::io;
use std::net::{Ipv4Addr, SocketAddr, SocketAddrV4, UdpSocket};
use std::time::{Duration, Instant};

/// Largest datagram received (NatNet frames can approach the 64 KiB UDP limit).
pub const MAX_DATAGRAM: usize = 65_536;

/// Binds a unicast receiver at `addr` (e.g. `0.0.0.0:9870` or `127.0.0.1:0`).
pub fn bind_unicast(addr: SocketAddr) -> io::Result<UdpSocket> {
    UdpSocket::bind(addr)
}

/// Binds `0.0.0.0:port` and joins `group` on the interface with address `interface`
/// (`127.0.0.1` for loopback tests, the lab NIC's address on the rig).
pub fn bind_multicast(group: Ipv4Addr, port: u16, interface: Ipv4Addr) -> io::Result<UdpSocket> {
    if !group.is_multicast() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{group} is not an IPv4 multicast group (224.0.0.0/4)"),
        ));
    }
    let socket = UdpSocket::bind(SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, port))?;
    socket.join_multicast_v4(&group, &interface)?;
    Ok(socket)
}

/// A sender whose multicast datagrams leave through the interface with address `interface` and
/// loop back to receivers on this host (for the simulated plant and the tests).
pub fn multicast_sender(interface: Ipv4Addr) -> io::Result<UdpSocket> {
    let socket = UdpSocket::bind(SocketAddrV4::new(interface, 0))?;
    socket.set_multicast_loop_v4(true)?;
    set_multicast_interface(&socket, interface)?;
    Ok(socket)
}

fn set_multicast_interface(socket: &UdpSocket, interface: Ipv4Addr) -> io::Result<()> {
    use std::os::fd::AsRawFd;
    let addr = libc::in_addr {
        s_addr: u32::from_ne_bytes(interface.octets()),
    };
    // SAFETY: a valid socket descriptor, a pointer to a live in_addr and its exact size.
    let rc = unsafe {
        libc::setsockopt(
            socket.as_raw_fd(),
            libc::IPPROTO_IP,
            libc::IP_MULTICAST_IF,
            (&addr as *const libc::in_addr).cast(),
            std::mem::size_of::<libc::in_addr>() as libc::socklen_t,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// Receives one datagram into `buf`, waiting until `deadline` at most; `Ok(None)` on time-out.
pub fn recv_until(
    socket: &UdpSocket,
    buf: &mut [u8],
    deadline: Instant,
) -> io::Result<Option<(usize, SocketAddr)>> {
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(None);
        }
        socket.set_read_timeout(Some(left.max(Duration::from_millis(1))))?;
        match socket.recv_from(buf) {
            Ok(got) => return Ok(Some(got)),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                ) => {}
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unicast_round_trip_and_timeout() {
        let rx = bind_unicast("127.0.0.1:0".parse().unwrap()).unwrap();
        let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
        tx.send_to(b"hello", rx.local_addr().unwrap()).unwrap();
        let mut buf = [0u8; 64];
        let deadline = Instant::now() + Duration::from_secs(2);
        let (n, _) = recv_until(&rx, &mut buf, deadline).unwrap().unwrap();
        assert_eq!(&buf[..n], b"hello");
        let soon = Instant::now() + Duration::from_millis(20);
        assert!(recv_until(&rx, &mut buf, soon).unwrap().is_none());
    }

    #[test]
    fn refuses_a_unicast_group() {
        assert!(bind_multicast(Ipv4Addr::new(10, 0, 0, 1), 0, Ipv4Addr::LOCALHOST).is_err());
    }
}
