//! MCAP recording and reading (`graspkit node --record`, `graspkit replay`).
//!
//! Files are in the MCAP `ros2` profile, so Foxglove, the Python `mcap-ros2-support`
//! reader, `rosbags` and `ros2 bag` (MCAP storage plugin) open them:
//! - schema encoding `ros2msg`, the schema being the full dependency text
//!   ([`schemas::schema_text`]);
//! - message encoding `cdr`: the bytes the node publishes (cdr-encoding, the
//!   serializer of ros2-client/RustDDS, little endian, with the 4-byte encapsulation
//!   header `00 01 00 00`);
//! - log time = when graspkit received (inputs) or published (outputs) the message,
//!   publish time = its header stamp (ns since the epoch);
//! - zstd chunks, closed at least every [`RecorderOptions::flush_interval`], so a
//!   process killed with SIGKILL leaves a file whose complete chunks
//!   [`reader::read_messages`] (and the mcap readers) recover, and the blocks already
//!   written of its open chunk `read_messages` recovers too;
//! - per-channel consecutive `sequence` numbers and a metadata record
//!   [`reader::RECORDER_METADATA`], so a reader counts lost messages;
//! - a metadata record `graspkit` (version, hand model, config used).
//!
//! [`replay`] feeds a recording through the node's message → pipeline → message
//! conversion ([`crate::ros::processor::NodeCore`]).

pub mod reader;
pub mod rosbag2;
pub mod schemas;
pub mod writer;

pub use reader::{read_messages, ReadReport, RecordedMessage};
pub use rosbag2::OfferedQos;
pub use writer::{Recorder, RecorderOptions};

use thiserror::Error;

/// Errors of recording and reading.
#[derive(Debug, Error)]
pub enum RecordError {
    /// A file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The mcap writer failed.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be encoded or decoded as CDR.
    #[error("CDR {what}: {message}")]
    Cdr {
        /// The type or topic.
        what: String,
        /// The cause.
        message: String,
    },
    /// No embedded definition for a message type.
    #[error("no message definition for `{0}`")]
    UnknownType(String),
    /// The input is not an MCAP file (or directory of one) that can be read.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// Result of this module.
pub type RecordResult<T> = Result<T, RecordError>;

/// The CDR encapsulation header of little-endian plain CDR (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Appends `msg` as CDR (encapsulation header, then the little-endian body) to `buf`
/// after clearing it.
///
/// # Errors
/// A value the CDR serializer refuses (it does not happen for the node's messages).
pub fn encode_cdr<T: serde::Serialize>(msg: &T, buf: &mut Vec<u8>) -> RecordResult<()> {
    buf.clear();
    buf.extend_from_slice(&CDR_LE_HEADER);
    // Alignment is relative to the start of the body, which is where the serializer
    // starts counting.
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut *buf, msg).map_err(|e| {
        RecordError::Cdr {
            what: std::any::type_name::<T>().into(),
            message: e.to_string(),
        }
    })
}

/// Decodes a CDR message (with its encapsulation header, little or big endian).
///
/// # Errors
/// Too short, an unknown encapsulation, or a body that is not a `T`.
pub fn decode_cdr<T: serde::de::DeserializeOwned>(data: &[u8]) -> RecordResult<T> {
    let err = |m: String| RecordError::Cdr {
        what: std::any::type_name::<T>().into(),
        message: m,
    };
    if data.len() < 4 {
        return Err(err(format!(
            "{} bytes, no encapsulation header",
            data.len()
        )));
    }
    let body = &data[4..];
    let r = match (data[0], data[1]) {
        (0, 1) | (0, 3) => {
            cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body).map(|(v, _)| v)
        }
        (0, 0) | (0, 2) => {
            cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body).map(|(v, _)| v)
        }
        (a, b) => return Err(err(format!("unsupported encapsulation {a:#04x} {b:#04x}"))),
    };
    r.map_err(|e| err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_cdr_is_an_error() {
        #[derive(serde::Serialize, serde::Deserialize, Debug, Default)]
        struct Named {
            name: Vec<String>,
            position: Vec<f64>,
        }
        let m = Named {
            name: vec!["a".into(), "b".into()],
            position: vec![1.0, 2.0],
        };
        let mut buf = Vec::new();
        encode_cdr(&m, &mut buf).unwrap();
        assert_eq!(&buf[..4], &CDR_LE_HEADER);
        for n in 0..buf.len() {
            assert!(decode_cdr::<Named>(&buf[..n]).is_err(), "{n} bytes");
        }
    }
}
