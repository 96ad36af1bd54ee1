//! The `socketcan` backend: one SocketCAN interface per bus index, through the `socketcan`
//! crate. Bus index `i` of a frame is the `i`-th configured interface.
//!
//! The frame layer (Cairn's [`CanFrame`] to and from the kernel's) and the cycle logic are
//! generic over [`CanPort`], so they are unit-tested with an in-memory port; [`CanSocket`] is the
//! real one. Sockets are non-blocking; the wait for replies is one `ppoll(2)` over every
//! interface until the deadline, to the nanosecond.

use std::io;
use std::os::fd::{AsRawFd, RawFd};
use std::sync::Arc;

use shared_types::CanFrame;
use socketcan::{CanSocket, EmbeddedFrame, ExtendedId, Id, Socket, StandardId};

use crate::bus::{Bus, BusReceiveError, BusSendError, Frames};

/// One CAN interface, as the backend needs it.
pub trait CanPort {
    /// Queues `frame` for sending (its `bus` field is ignored).
    fn send(&mut self, frame: &CanFrame) -> io::Result<()>;
    /// The next received frame, without blocking; `None` when nothing is queued.
    fn try_receive(&mut self) -> io::Result<Option<CanFrame>>;
    /// The descriptor to wait on, `None` for a port that answers synchronously.
    fn fd(&self) -> Option<RawFd>;
}

/// Cairn's frame as a kernel CAN frame; `None` for an id or length the frame cannot carry.
pub fn to_socketcan(f: &CanFrame) -> Option<socketcan::CanFrame> {
    let id: Id = if f.extended != 0 { ExtendedId::new(f.id)?.into() } else { StandardId::new(u16::try_from(f.id).ok()?)?.into() };
    let data = f.data.get(..usize::from(f.dlc))?;
    socketcan::CanFrame::new(id, data)
}

/// A received data frame as Cairn's frame on bus `bus`; `None` for remote and error frames,
/// which carry no motor data.
pub fn from_socketcan(f: &socketcan::CanFrame, bus: u8) -> Option<CanFrame> {
    if !matches!(f, socketcan::CanFrame::Data(_)) {
        return None;
    }
    let (id, extended) = match f.id() {
        Id::Standard(s) => (u32::from(s.as_raw()), 0),
        Id::Extended(e) => (e.as_raw(), 1),
    };
    let d = f.data();
    let mut data = [0u8; 8];
    let n = d.len().min(8);
    data[..n].copy_from_slice(&d[..n]);
    Some(CanFrame { id, bus, dlc: n as u8, extended, _pad: 0, data })
}

/// A SocketCAN socket as a [`CanPort`].
pub struct SocketPort(CanSocket);

impl SocketPort {
    /// Opens interface `name` (for instance `can0`, `vcan0`) non-blocking.
    pub fn open(name: &str) -> io::Result<Self> {
        let s = CanSocket::open(name)?;
        s.set_nonblocking(true)?;
        Ok(Self(s))
    }
}

impl CanPort for SocketPort {
    fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
        let f = to_socketcan(frame).ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "frame id or length out of range"))?;
        self.0.write_frame(&f)
    }

    fn try_receive(&mut self) -> io::Result<Option<CanFrame>> {
        loop {
            match self.0.read_frame() {
                // Remote and error frames carry no motor data: skip to the next one.
                Ok(f) => match from_socketcan(&f, 0) {
                    Some(c) => return Ok(Some(c)),
                    None => continue,
                },
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return Ok(None),
                Err(e) => return Err(e),
            }
        }
    }

    fn fd(&self) -> Option<RawFd> {
        Some(self.0.as_raw_fd())
    }
}

/// The SocketCAN bus: ports by bus index.
pub struct SocketCanBus<P: CanPort = SocketPort> {
    // Shared names: an error names its interface without allocating.
    ports: Vec<(Arc<str>, P)>,
    pollfds: Vec<libc::pollfd>,
}

/// Opening the SocketCAN interfaces failed.
#[derive(Debug, thiserror::Error)]
#[error("cannot open CAN interface `{interface}` (bus {bus}): {source}")]
pub struct SocketCanOpenError {
    /// Interface name.
    pub interface: String,
    /// Bus index.
    pub bus: usize,
    /// The system's reason.
    pub source: io::Error,
}

impl SocketCanBus<SocketPort> {
    /// Opens every interface, bus `i` on `interfaces[i]`.
    pub fn open(interfaces: &[String]) -> Result<Self, SocketCanOpenError> {
        let ports = interfaces
            .iter()
            .enumerate()
            .map(|(bus, name)| {
                SocketPort::open(name).map(|p| (name.clone(), p)).map_err(|source| SocketCanOpenError { interface: name.clone(), bus, source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self::with_ports(ports))
    }
}

impl<P: CanPort> SocketCanBus<P> {
    /// A bus over given ports (named for messages), bus `i` on `ports[i]`.
    pub fn with_ports(ports: Vec<(String, P)>) -> Self {
        let pollfds = ports.iter().filter_map(|(_, p)| p.fd()).map(|fd| libc::pollfd { fd, events: libc::POLLIN, revents: 0 }).collect();
        let ports = ports.into_iter().map(|(name, p)| (Arc::from(name), p)).collect();
        Self { ports, pollfds }
    }

    fn drain(&mut self, replies: &mut Frames) -> Result<(), BusReceiveError> {
        for (bus, (name, port)) in self.ports.iter_mut().enumerate() {
            while replies.remaining() > 0 {
                match port.try_receive() {
                    Ok(Some(mut f)) => {
                        f.bus = bus as u8;
                        replies.push(f);
                    }
                    Ok(None) => break,
                    Err(source) => return Err(BusReceiveError::Io { bus: bus as u8, interface: Arc::clone(name), source }),
                }
            }
        }
        Ok(())
    }
}

impl<P: CanPort> Bus for SocketCanBus<P> {
    type Frame = CanFrame;

    fn send(&mut self, frames: &[CanFrame]) -> Result<(), BusSendError> {
        let buses = self.ports.len();
        for f in frames {
            let (name, port) = self.ports.get_mut(usize::from(f.bus)).ok_or(BusSendError::NoSuchBus { bus: f.bus, buses })?;
            port.send(f).map_err(|source| BusSendError::Io { bus: f.bus, interface: Arc::clone(name), source })?;
        }
        Ok(())
    }

    fn receive_until(&mut self, deadline_ns: u64, expected: usize, replies: &mut Frames) -> Result<usize, BusReceiveError> {
        let start = replies.len();
        loop {
            self.drain(replies)?;
            let now = cairn_runtime::monotonic_ns();
            if replies.len() - start >= expected || replies.remaining() == 0 || now >= deadline_ns || self.pollfds.is_empty() {
                return Ok(replies.len() - start);
            }
            // ppoll, not poll: the reply window is a fraction of a millisecond, which poll's
            // millisecond timeout would round to a whole cycle.
            let left = deadline_ns - now;
            let ts = libc::timespec { tv_sec: (left / 1_000_000_000) as libc::time_t, tv_nsec: (left % 1_000_000_000) as libc::c_long };
            // SAFETY: `pollfds` is a valid array of `len` pollfd structs owned by self; `ts` is
            // valid for the call; a null signal mask leaves the mask alone.
            let r = unsafe { libc::ppoll(self.pollfds.as_mut_ptr(), self.pollfds.len() as libc::nfds_t, &ts, core::ptr::null()) };
            if r < 0 {
                let e = io::Error::last_os_error();
                if e.kind() != io::ErrorKind::Interrupted {
                    return Err(BusReceiveError::Poll(e));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cairn_bus_protocol::mit::{decode_command, encode_command, encode_reply, MitCommand, MitFrame, MitReply, MitScale};
    use std::collections::VecDeque;

    const S: MitScale = MitScale::MINI_CHEETAH;

    /// An in-memory interface whose motors (ids `motors`) answer every command frame at once,
    /// as a real MIT motor does, passing every frame through the kernel frame conversion.
    struct FakeMotors {
        motors: Vec<u8>,
        queue: VecDeque<socketcan::CanFrame>,
        sent: Vec<CanFrame>,
    }

    impl CanPort for FakeMotors {
        fn send(&mut self, frame: &CanFrame) -> io::Result<()> {
            let wire = to_socketcan(frame).ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "unencodable"))?;
            let seen = from_socketcan(&wire, frame.bus).expect("data frame");
            self.sent.push(seen);
            let id = seen.id as u8;
            if self.motors.contains(&id) {
                if let Ok(MitFrame::Command(c)) = decode_command(&S, seen.id, &seen) {
                    let r = MitReply { motor_id: id, position_rad: c.position_rad, velocity_rad_s: 0.0, torque_nm: 0.0 };
                    self.queue.push_back(to_socketcan(&encode_reply(&S, 0, 0, &r).unwrap()).unwrap());
                }
            }
            Ok(())
        }
        fn try_receive(&mut self) -> io::Result<Option<CanFrame>> {
            Ok(self.queue.pop_front().and_then(|f| from_socketcan(&f, 0)))
        }
        fn fd(&self) -> Option<RawFd> {
            None
        }
    }

    fn fake(motors: &[u8]) -> FakeMotors {
        FakeMotors { motors: motors.to_vec(), queue: VecDeque::new(), sent: Vec::new() }
    }

    /// A port whose descriptor is a pipe: each byte written to the pipe is one reply frame.
    struct PipePort {
        read_fd: RawFd,
        frame: CanFrame,
    }

    impl CanPort for PipePort {
        fn send(&mut self, _: &CanFrame) -> io::Result<()> {
            Ok(())
        }
        fn try_receive(&mut self) -> io::Result<Option<CanFrame>> {
            let mut b = [0u8; 1];
            // SAFETY: reading one byte into a valid buffer from a descriptor we own.
            let n = unsafe { libc::read(self.read_fd, b.as_mut_ptr().cast(), 1) };
            Ok((n == 1).then_some(self.frame))
        }
        fn fd(&self) -> Option<RawFd> {
            Some(self.read_fd)
        }
    }

    fn pipe_port() -> (PipePort, RawFd) {
        let mut fds = [0; 2];
        // SAFETY: `fds` is a valid out-array of two descriptors.
        assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_NONBLOCK) }, 0);
        let frame = encode_reply(&S, 0, 0, &MitReply { motor_id: 1, position_rad: 0.0, velocity_rad_s: 0.0, torque_nm: 0.0 }).unwrap();
        (PipePort { read_fd: fds[0], frame }, fds[1])
    }

    #[test]
    fn a_quiet_bus_is_waited_on_until_the_deadline_and_gives_no_frames() {
        let (port, _write_fd) = pipe_port();
        let mut bus = SocketCanBus::with_ports(vec![("pipe".into(), port)]);
        let deadline = cairn_runtime::monotonic_ns() + 3_000_000;
        let mut rx = Frames::default();
        assert_eq!(bus.receive_until(deadline, 1, &mut rx).unwrap(), 0);
        assert!(cairn_runtime::monotonic_ns() >= deadline, "returned before the deadline");
    }

    #[test]
    fn a_reply_arriving_during_the_wait_is_collected() {
        let (port, write_fd) = pipe_port();
        let mut bus = SocketCanBus::with_ports(vec![("pipe".into(), port)]);
        let writer = std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_millis(2));
            // SAFETY: writing one byte from a valid buffer to a descriptor we own.
            unsafe { libc::write(write_fd, [1u8].as_ptr().cast(), 1) };
        });
        let mut rx = Frames::default();
        let got = bus.receive_until(cairn_runtime::monotonic_ns() + 10_000_000_000, 1, &mut rx).unwrap();
        writer.join().unwrap();
        assert_eq!((got, rx.as_slice()[0].bus, rx.as_slice()[0].data[0]), (1, 0, 1));
    }

    #[test]
    fn frames_survive_the_kernel_frame_conversion_bit_for_bit() {
        let mut f = encode_command(&S, 1, 0x123, &MitCommand::damping(1.0)).unwrap();
        assert_eq!(from_socketcan(&to_socketcan(&f).unwrap(), 1), Some(f));
        f.extended = 1;
        f.id = 0x1ABC_DEF0;
        assert_eq!(from_socketcan(&to_socketcan(&f).unwrap(), 1), Some(f));
        f.dlc = 3;
        f.data[3..].fill(0);
        assert_eq!(from_socketcan(&to_socketcan(&f).unwrap(), 1), Some(f));
    }

    #[test]
    fn a_frame_the_wire_cannot_carry_is_refused_not_truncated() {
        let mut f = encode_command(&S, 0, 1, &MitCommand::damping(1.0)).unwrap();
        f.id = 0x800;
        assert!(to_socketcan(&f).is_none(), "an 11-bit id above 0x7FF");
        f.id = 1;
        f.dlc = 9;
        assert!(to_socketcan(&f).is_none(), "a length above 8");
    }

    #[test]
    fn an_exchange_reaches_each_motor_on_its_own_bus_and_tags_replies_with_the_bus() {
        let mut bus = SocketCanBus::with_ports(vec![("a".into(), fake(&[1, 2])), ("b".into(), fake(&[1]))]);
        let cmd = |b: u8, id: u32, p: f64| encode_command(&S, b, id, &MitCommand { position_rad: p, ..MitCommand::damping(0.0) }).unwrap();
        let tx = [cmd(0, 1, 1.0), cmd(0, 2, 2.0), cmd(1, 1, 3.0), cmd(1, 2, 4.0)];
        let mut rx = Frames::default();
        let got = bus.exchange(&tx, 4, u64::MAX, &mut rx).unwrap();
        // Bus 1 has no motor 2: three replies, each tagged with the bus it came in on.
        assert_eq!(got, 3);
        let tags: Vec<(u8, u8)> = rx.as_slice().iter().map(|f| (f.bus, f.data[0])).collect();
        assert_eq!(tags, [(0, 1), (0, 2), (1, 1)]);
        assert_eq!(bus.ports[1].1.sent.len(), 2);
        assert!(matches!(bus.send(&[cmd(2, 1, 0.0)]), Err(BusSendError::NoSuchBus { bus: 2, buses: 2 })));
    }
}
