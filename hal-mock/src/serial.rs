//! Serial links (SRC and ASC) carrying real encoded frames, with optional impairments.
//!
//! A [`Link`] joins a peer (the simulated SRC or antenna servo controller) to the board's
//! [`SerialPort`]. Every byte has an arrival time: the frame's send time plus the configured
//! latency plus its position on the wire at the configured baud rate (10 bits per byte, 8N1). The
//! port's non-blocking `read` returns only bytes that have arrived by the harness clock, so late
//! frames land in a later scan. Loss drops whole frames; corruption flips each bit with the
//! configured bit-error rate; a link that is down (cable pulled) carries nothing. Impairments
//! draw from a seeded PCG generator (`rand_pcg`, a small, portable and reproducible generator
//! from the rand project), so a run is repeatable from its seed.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::convert::Infallible;
use std::rc::Rc;

use embedded_hal_nb::serial::{ErrorType, Read, Write};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::audit::{frame_spans, DirectionAudit, FrameCounts};
use crate::harness::SharedHarness;

/// A link shared between the peer simulator and the board's port.
pub type SharedLink = Rc<RefCell<Link>>;

/// Impairments of one link (both directions).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkConfig {
    /// Fixed transport latency \[µs\].
    pub latency_us: u64,
    /// Line rate [bit/s], 10 bits per byte; 0 = bytes arrive together.
    pub baud: u32,
    /// Probability that a whole frame is lost (0..1).
    pub frame_loss: f64,
    /// Probability that any one bit is flipped (0..1).
    pub bit_error_rate: f64,
}

impl LinkConfig {
    /// A clean link: no latency, no loss, no corruption, 115200 baud.
    pub const CLEAN: LinkConfig = LinkConfig {
        latency_us: 0,
        baud: 115_200,
        frame_loss: 0.0,
        bit_error_rate: 0.0,
    };
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self::CLEAN
    }
}

/// Traffic counters of one link.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Frames offered by the peer.
    pub frames_sent: u64,
    /// Frames dropped (loss or link down).
    pub frames_lost: u64,
    /// Bits flipped by corruption (both directions).
    pub bits_flipped: u64,
    /// Bytes delivered to the board.
    pub bytes_to_board: u64,
    /// Bytes written by the board.
    pub bytes_from_board: u64,
}

/// One serial link with its two byte queues.
#[derive(Debug)]
pub struct Link {
    config: LinkConfig,
    /// Wire time of one byte [ns], from the baud rate.
    byte_ns: u64,
    rng: Pcg64Mcg,
    /// Link down: every frame in both directions is lost.
    pub down: bool,
    /// Frames on their way to the board (as bursts: a frame's bytes follow each other on
    /// the wire, so a read copies the arrived part of a slice instead of popping bytes).
    to_board: VecDeque<Burst>,
    /// Bursts of bytes from the board on their way to the peer.
    from_board: VecDeque<Burst>,
    /// Bytes the board wrote at `pending_at_us`, not yet on the wire.
    pending: Vec<u8>,
    /// When the pending bytes were written [µs].
    pending_at_us: u64,
    /// The wire towards the board is busy until this time [ns].
    to_board_free_ns: u64,
    /// The wire from the board is busy until this time [ns].
    from_board_free_ns: u64,
    /// Byte buffers of delivered bursts, for the next ones (no allocation per frame).
    spare: Vec<Vec<u8>>,
    stats: LinkStats,
    /// The frame audit, towards the board and from it (`None` unless enabled).
    audit: Option<Box<[DirectionAudit; 2]>>,
}

/// Which [`Link::audit`] direction: towards the board.
pub const TO_BOARD: usize = 0;
/// Which [`Link::audit`] direction: from the board.
pub const FROM_BOARD: usize = 1;

impl Link {
    /// A link with `config`, its impairments seeded with `seed`.
    pub fn new(config: LinkConfig, seed: u64) -> Self {
        Self {
            config,
            byte_ns: Self::byte_ns_of(&config),
            rng: Pcg64Mcg::seed_from_u64(seed),
            down: false,
            to_board: VecDeque::new(),
            from_board: VecDeque::new(),
            pending: Vec::with_capacity(512),
            pending_at_us: 0,
            to_board_free_ns: 0,
            from_board_free_ns: 0,
            spare: Vec::new(),
            stats: LinkStats::default(),
            audit: None,
        }
    }

    /// Starts the frame audit ([`crate::audit`]) of both directions, from zero.
    pub fn enable_audit(&mut self) {
        self.audit = Some(Box::default());
    }

    /// The audit's counts, towards the board ([`TO_BOARD`]) and from it ([`FROM_BOARD`]),
    /// if enabled.
    pub fn audit(&self) -> Option<[FrameCounts; 2]> {
        self.audit.as_ref().map(|a| [a[0].counts(), a[1].counts()])
    }

    /// Ends the audit's run: every byte still on the wire reaches the monitors, as if the
    /// line were read once more after all of it arrived.
    pub fn drain_audit(&mut self) {
        if self.audit.is_none() {
            return;
        }
        if !self.pending.is_empty() {
            self.flush_pending();
        }
        let mut rest = Vec::new();
        take_arrived(&mut self.to_board, u64::MAX, &mut rest, &mut self.spare);
        let mut back = Vec::new();
        take_arrived(&mut self.from_board, u64::MAX, &mut back, &mut self.spare);
        if let Some(a) = self.audit.as_mut() {
            a[TO_BOARD].arrived(&rest);
            a[FROM_BOARD].arrived(&back);
        }
    }

    /// The link wrapped for sharing.
    pub fn shared(self) -> SharedLink {
        Rc::new(RefCell::new(self))
    }

    /// The impairments.
    pub fn config(&self) -> LinkConfig {
        self.config
    }

    /// Change the impairments (e.g. a fault switching corruption on).
    pub fn set_config(&mut self, config: LinkConfig) {
        if config != self.config {
            self.byte_ns = Self::byte_ns_of(&config);
            self.config = config;
        }
    }

    /// Traffic counters.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// Wire time of one byte (10 bits) [ns]; 0 without a line rate.
    fn byte_time_ns(&self) -> u64 {
        self.byte_ns
    }

    fn byte_ns_of(config: &LinkConfig) -> u64 {
        if config.baud == 0 {
            0
        } else {
            10_000_000_000 / u64::from(config.baud)
        }
    }

    #[cold]
    fn flip_bits(&mut self, mut b: u8) -> u8 {
        let ber = self.config.bit_error_rate;
        for bit in 0..8 {
            if self.rng.random::<f64>() < ber {
                b ^= 1 << bit;
                self.stats.bits_flipped += 1;
            }
        }
        b
    }

    /// The peer sends `frame` at simulation time `now_us`.
    pub fn send_to_board(&mut self, now_us: u64, frame: &[u8]) {
        self.stats.frames_sent += 1;
        let lost =
            self.config.frame_loss > 0.0 && self.rng.random::<f64>() < self.config.frame_loss;
        if self.down || lost {
            self.stats.frames_lost += 1;
            if let Some(a) = self.audit.as_mut() {
                a[TO_BOARD].lost(frame_spans(frame).len() as u64);
            }
            return;
        }
        // Times on the wire in ns, so that byte times do not round up one by one and no
        // division is needed per byte.
        let byte_ns = self.byte_time_ns();
        let latency_ns = self.config.latency_us * 1000;
        let start_ns = self.to_board_free_ns.max(now_us * 1000);
        self.to_board_free_ns = start_ns + byte_ns * frame.len() as u64;
        if frame.is_empty() {
            return;
        }
        let mut bytes = self.spare.pop().unwrap_or_default();
        if self.config.bit_error_rate > 0.0 {
            bytes.extend(frame.iter().map(|&b| self.flip_bits(b)));
        } else {
            bytes.extend_from_slice(frame);
        }
        if let Some(a) = self.audit.as_mut() {
            let (n, bad) = damaged(frame, &bytes);
            a[TO_BOARD].sent(n, bad);
        }
        // byte i arrives when its 10 bits are through, plus the latency
        self.to_board.push_back(Burst {
            first_arrival_ns: start_ns + byte_ns + latency_ns,
            byte_ns,
            bytes,
            taken: 0,
        });
    }

    /// Bytes from the board that have reached the peer by `now_us`, appended to `out`.
    pub fn receive_from_board(&mut self, now_us: u64, out: &mut Vec<u8>) {
        if !self.pending.is_empty() {
            self.flush_pending();
        }
        let before = out.len();
        take_arrived(&mut self.from_board, now_us * 1000, out, &mut self.spare);
        if let (Some(a), Some(new)) = (self.audit.as_mut(), out.get(before..)) {
            a[FROM_BOARD].arrived(new);
        }
    }

    /// Moves every byte that has reached the board by `now_us` into `out`, in order.
    pub(crate) fn board_read_arrived(&mut self, now_us: u64, out: &mut Vec<u8>) {
        let before = out.len();
        take_arrived(&mut self.to_board, now_us * 1000, out, &mut self.spare);
        self.stats.bytes_to_board += (out.len() - before) as u64;
        if let (Some(a), Some(new)) = (self.audit.as_mut(), out.get(before..)) {
            a[TO_BOARD].arrived(new);
        }
    }

    /// The next byte that has reached the board by `now_us`, if any.
    #[cfg(test)]
    pub(crate) fn board_read(&mut self, now_us: u64) -> Option<u8> {
        let burst = self.to_board.front_mut()?;
        let next = burst.bytes.get(burst.taken).copied()?;
        let at_ns = burst.first_arrival_ns + burst.taken as u64 * burst.byte_ns;
        if at_ns > now_us * 1000 {
            return None;
        }
        burst.taken += 1;
        if burst.taken >= burst.bytes.len() {
            self.to_board.pop_front();
        }
        self.stats.bytes_to_board += 1;
        Some(next)
    }

    #[cfg(test)]
    pub(crate) fn board_write(&mut self, now_us: u64, b: u8) {
        self.board_write_all(now_us, &[b]);
    }

    /// The board wrote `bytes` at `now_us`, one after the other (as many `board_write`s).
    pub(crate) fn board_write_all(&mut self, now_us: u64, bytes: &[u8]) {
        if bytes.is_empty() {
            return;
        }
        if !self.pending.is_empty() && now_us != self.pending_at_us {
            self.flush_pending();
        }
        self.stats.bytes_from_board += bytes.len() as u64;
        if self.down {
            if let Some(a) = self.audit.as_mut() {
                a[FROM_BOARD].lost(frame_spans(bytes).len() as u64);
            }
            return;
        }
        self.pending_at_us = now_us;
        self.pending.extend_from_slice(bytes);
    }

    /// Put the bytes the board wrote at `pending_at_us` on the wire: one after the other from
    /// then (or when the wire is free), corrupted as configured. Done in a batch, not per
    /// `write` call, because a scan writes a whole status frame at one instant.
    fn flush_pending(&mut self) {
        let spare = self.spare.pop().unwrap_or_default();
        let mut bytes = std::mem::replace(&mut self.pending, spare);
        // the audit compares with what was written only where bits can flip
        let original =
            (self.audit.is_some() && self.config.bit_error_rate > 0.0).then(|| bytes.clone());
        if self.config.bit_error_rate > 0.0 {
            for b in bytes.iter_mut() {
                *b = self.flip_bits(*b);
            }
        }
        if let Some(a) = self.audit.as_mut() {
            let (n, bad) = damaged(original.as_deref().unwrap_or(&bytes), &bytes);
            a[FROM_BOARD].sent(n, bad);
        }
        let byte_ns = self.byte_time_ns();
        let start_ns = self.from_board_free_ns.max(self.pending_at_us * 1000);
        self.from_board_free_ns = start_ns + byte_ns * bytes.len() as u64;
        self.from_board.push_back(Burst {
            first_arrival_ns: start_ns + byte_ns + self.config.latency_us * 1000,
            byte_ns,
            bytes,
            taken: 0,
        });
    }
}

/// The frames of `original` and how many of them arrive damaged as `received` (a bit flipped
/// anywhere in the frame or its own delimiters).
fn damaged(original: &[u8], received: &[u8]) -> (u64, u64) {
    let spans = frame_spans(original);
    let bad = spans
        .iter()
        .filter(|&&(a, b)| original.get(a..b) != received.get(a..b))
        .count();
    (spans.len() as u64, bad as u64)
}

/// Moves the bytes of `queue`'s bursts that have arrived by `now_ns` to `out`, in order
/// (a burst is passed only when all of it has arrived); spent buffers go to `spare`.
fn take_arrived(
    queue: &mut VecDeque<Burst>,
    now_ns: u64,
    out: &mut Vec<u8>,
    spare: &mut Vec<Vec<u8>>,
) {
    while let Some(burst) = queue.front_mut() {
        if burst.first_arrival_ns > now_ns {
            break;
        }
        let arrived = match (now_ns - burst.first_arrival_ns).checked_div(burst.byte_ns) {
            Some(n) => usize::try_from(n).unwrap_or(usize::MAX).saturating_add(1),
            None => usize::MAX,
        }
        .min(burst.bytes.len());
        if let Some(new) = burst.bytes.get(burst.taken..arrived) {
            out.extend_from_slice(new);
        }
        burst.taken = burst.taken.max(arrived);
        if burst.taken < burst.bytes.len() {
            break;
        }
        if let Some(mut done) = queue.pop_front().map(|b| b.bytes) {
            done.clear();
            spare.push(done);
        }
    }
}

/// Bytes sent at one instant (a frame, or what the board wrote in a scan), as they travel:
/// byte `i` arrives at `first_arrival_ns + i·byte_ns`.
#[derive(Debug)]
struct Burst {
    first_arrival_ns: u64,
    byte_ns: u64,
    bytes: Vec<u8>,
    /// Bytes already handed to the peer.
    taken: usize,
}

/// The board's UART on one link (implements `embedded_hal_nb::serial::Read` and `Write`).
///
/// The port has a FIFO each way, so that the firmware's byte-by-byte calls cost no `RefCell`
/// borrow and no link call per byte; the bytes and their times are those of a port without
/// them:
/// - receive: a read that finds the FIFO empty moves every byte that has arrived by then from
///   the link into it (bytes arrive in order, so later reads see the same bytes in the same
///   order; the link counts them as delivered when they move);
/// - transmit: written bytes wait until `flush` (`embedded_hal_nb`'s `flush` is what
///   guarantees nothing is still buffered), then go to the link in one slice, stamped with
///   the time of the first write since the last flush. A scan writes its bytes and flushes
///   at one instant, so that is the time every byte was written.
pub struct SerialPort {
    link: SharedLink,
    harness: SharedHarness,
    /// Received, not yet read: `rx[rx_read..]`.
    rx: Vec<u8>,
    rx_read: usize,
    /// Written, not yet flushed.
    tx: Vec<u8>,
    /// When the first byte in `tx` was written [µs].
    tx_at_us: u64,
}

impl SerialPort {
    /// The board side of `link`, timed by `harness`.
    pub fn new(link: SharedLink, harness: SharedHarness) -> Self {
        Self {
            link,
            harness,
            rx: Vec::with_capacity(512),
            rx_read: 0,
            tx: Vec::with_capacity(512),
            tx_at_us: 0,
        }
    }

    fn flush_tx(&mut self) {
        if !self.tx.is_empty() {
            self.link
                .borrow_mut()
                .board_write_all(self.tx_at_us, &self.tx);
            self.tx.clear();
        }
    }
}

impl ErrorType for SerialPort {
    type Error = Infallible;
}

impl Read<u8> for SerialPort {
    fn read(&mut self) -> nb::Result<u8, Infallible> {
        if self.rx_read >= self.rx.len() {
            self.rx.clear();
            self.rx_read = 0;
            let now = self.harness.borrow().time_us;
            self.link.borrow_mut().board_read_arrived(now, &mut self.rx);
        }
        let b = self.rx.get(self.rx_read).copied();
        if b.is_some() {
            self.rx_read += 1;
        }
        b.ok_or(nb::Error::WouldBlock)
    }
}

impl Write<u8> for SerialPort {
    fn write(&mut self, word: u8) -> nb::Result<(), Infallible> {
        if self.tx.is_empty() {
            self.tx_at_us = self.harness.borrow().time_us;
        }
        self.tx.push(word);
        Ok(())
    }

    fn flush(&mut self) -> nb::Result<(), Infallible> {
        self.flush_tx();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::harness::Harness;

    fn drain(port: &mut SerialPort) -> Vec<u8> {
        let mut v = Vec::new();
        while let Ok(b) = port.read() {
            v.push(b);
        }
        v
    }

    #[test]
    fn bytes_arrive_after_latency_and_wire_time() {
        let h = Harness::new().shared();
        let cfg = LinkConfig {
            latency_us: 5_000,
            baud: 10_000,
            ..LinkConfig::CLEAN
        };
        let link = Link::new(cfg, 1).shared();
        let mut port = SerialPort::new(link.clone(), h.clone());
        link.borrow_mut().send_to_board(0, &[1, 2, 3]);
        // 1 ms per byte at 10 kbaud, plus 5 ms latency.
        h.borrow_mut().time_us = 5_999;
        assert!(drain(&mut port).is_empty());
        h.borrow_mut().time_us = 7_000;
        assert_eq!(drain(&mut port), vec![1, 2]);
        h.borrow_mut().time_us = 8_000;
        assert_eq!(drain(&mut port), vec![3]);
    }

    #[test]
    fn board_writes_reach_the_peer() {
        let h = Harness::new().shared();
        let link = Link::new(
            LinkConfig {
                baud: 0,
                ..LinkConfig::CLEAN
            },
            1,
        )
        .shared();
        let mut port = SerialPort::new(link.clone(), h);
        port.write(9).unwrap();
        port.write(8).unwrap();
        let mut out = Vec::new();
        link.borrow_mut().receive_from_board(0, &mut out);
        assert!(out.is_empty(), "buffered in the port until flushed");
        port.flush().unwrap();
        link.borrow_mut().receive_from_board(0, &mut out);
        assert_eq!(out, vec![9, 8]);
    }

    #[test]
    fn loss_and_corruption_follow_their_rates_and_seed() {
        let h = Harness::new().shared();
        let cfg = LinkConfig {
            baud: 0,
            frame_loss: 0.25,
            bit_error_rate: 0.01,
            latency_us: 0,
        };
        let run = |seed| {
            let link = Link::new(cfg, seed).shared();
            let mut port = SerialPort::new(link.clone(), h.clone());
            let mut got = Vec::new();
            for _ in 0..4000 {
                link.borrow_mut().send_to_board(0, &[0u8; 10]);
                got.extend(drain(&mut port));
            }
            let stats = link.borrow().stats();
            (got, stats)
        };
        let (got, stats) = run(7);
        let lost = stats.frames_lost as f64 / 4000.0;
        assert!((lost - 0.25).abs() < 0.03, "loss {lost}");
        let flipped: u32 = got.iter().map(|b| b.count_ones()).sum();
        assert_eq!(u64::from(flipped), stats.bits_flipped);
        let ber = f64::from(flipped) / (got.len() as f64 * 8.0);
        assert!((ber - 0.01).abs() < 0.002, "ber {ber}");
        assert_eq!(run(7).0, got, "same seed, same run");
        assert_ne!(run(8).0, got);
    }

    #[test]
    fn a_link_that_is_down_carries_nothing() {
        let h = Harness::new().shared();
        let link = Link::new(LinkConfig::CLEAN, 1).shared();
        let mut port = SerialPort::new(link.clone(), h.clone());
        link.borrow_mut().down = true;
        link.borrow_mut().send_to_board(0, &[1, 2]);
        h.borrow_mut().time_us = 1_000_000;
        assert!(drain(&mut port).is_empty());
        assert_eq!(link.borrow().stats().frames_lost, 1);
    }
}
