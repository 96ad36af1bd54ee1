//! Raw bus traffic: batches of CAN frames and of EtherCAT process-data images, exactly as the
//! wire carries them, so the motor-driver's protocol code runs unchanged against the simulator.

use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::validate::{Check, SampleValidateError, Validate};
use crate::Header;

/// Frames per CAN batch: 16 motors, each a command and a reply, with room to spare.
pub const MAX_CAN_FRAMES: usize = 64;
/// Process-data images per EtherCAT batch (one per slave).
pub const MAX_ETHERCAT_SLAVES: usize = 16;
/// Bytes of process data per slave.
pub const MAX_PDO_BYTES: usize = 64;

/// One classic CAN frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/CanFrame/v1")]
pub struct CanFrame {
    /// Arbitration id (11-bit standard, or 29-bit when `extended` is 1).
    pub id: u32,
    /// Index of the bus (interface) in the driver's config.
    pub bus: u8,
    /// Data length code, 0..=8.
    pub dlc: u8,
    /// 1 for a 29-bit id.
    pub extended: u8,
    /// Explicit padding (zero).
    pub _pad: u8,
    /// Payload; bytes past `dlc` are zero.
    pub data: [u8; 8],
}
crate::describe_struct!(CanFrame { id, bus, dlc, extended, _pad, data });

/// A batch of CAN frames exchanged in one control cycle.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/CanFrameBatch/v1")]
pub struct CanFrameBatch {
    /// Sample header.
    pub header: Header,
    /// Number of valid frames.
    pub len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Frames in bus order.
    pub frames: [CanFrame; MAX_CAN_FRAMES],
}
crate::describe_struct!(CanFrameBatch { header, len, _pad, frames [len] });
crate::impl_sample!(CanFrameBatch, "cairn/CanFrameBatch/v1");

impl Validate for CanFrameBatch {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("CanFrameBatch");
        let n = c.len("len", self.len, MAX_CAN_FRAMES)?;
        for (i, f) in self.frames[..n].iter().enumerate() {
            if f.dlc > 8 {
                return Err(SampleValidateError {
                    type_name: "CanFrameBatch",
                    field: "frames.dlc",
                    index: Some(i),
                    problem: crate::Problem::OutOfRange { value: f64::from(f.dlc), min: 0.0, max: 8.0 },
                });
            }
            let id_max = if f.extended != 0 { 0x1FFF_FFFF } else { 0x7FF };
            if f.id > id_max {
                return Err(SampleValidateError {
                    type_name: "CanFrameBatch",
                    field: "frames.id",
                    index: Some(i),
                    problem: crate::Problem::OutOfRange { value: f64::from(f.id), min: 0.0, max: f64::from(id_max) },
                });
            }
        }
        Ok(())
    }
}

/// The process-data image of one EtherCAT slave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/PdoImage/v1")]
pub struct PdoImage {
    /// Slave position on the ring.
    pub slave: u16,
    /// Valid bytes in `data`.
    pub len: u16,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Process data.
    pub data: [u8; MAX_PDO_BYTES],
}
crate::describe_struct!(PdoImage { slave, len, _pad, data });

/// A batch of EtherCAT process-data images exchanged in one cycle.
#[derive(Debug, Clone, Copy, Pod, Zeroable, ZeroCopySend)]
#[repr(C)]
#[type_name("cairn/EthercatPdoBatch/v1")]
pub struct EthercatPdoBatch {
    /// Sample header.
    pub header: Header,
    /// Number of valid images.
    pub len: u32,
    /// Explicit padding (zero).
    pub _pad: u32,
    /// Images in ring order.
    pub images: [PdoImage; MAX_ETHERCAT_SLAVES],
}
crate::describe_struct!(EthercatPdoBatch { header, len, _pad, images [len] });
crate::impl_sample!(EthercatPdoBatch, "cairn/EthercatPdoBatch/v1");

impl Validate for EthercatPdoBatch {
    fn validate(&self) -> Result<(), SampleValidateError> {
        let c = Check::new("EthercatPdoBatch");
        let n = c.len("len", self.len, MAX_ETHERCAT_SLAVES)?;
        for img in &self.images[..n] {
            c.len("images.len", u32::from(img.len), MAX_PDO_BYTES)?;
        }
        Ok(())
    }
}
