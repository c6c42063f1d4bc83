//! The `/frames` payload: a particle frame as a `foxglove.PointCloud` and back.

use super::*;

/// The point fields scmflow writes, in order (f32 each, stride 24).
const FIELDS: [&str; 6] = ["x", "y", "z", "vx", "vy", "vz"];

/// Why a `/frames` message could not be read as a particle frame.
#[derive(Debug, thiserror::Error)]
pub enum DecodeError {
    /// Not a `foxglove.PointCloud` protobuf.
    #[error("not a PointCloud: {0}")]
    Protobuf(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// Another point layout than scmflow's.
    #[error("unexpected point layout: fields {fields:?}, stride {stride} (scmflow writes {FIELDS:?}, 24)")]
    Layout {
        /// The fields found.
        fields: Vec<String>,
        /// The stride found \[bytes\].
        stride: usize,
    },
    /// Point data that is not a whole number of points.
    #[error("point data of {bytes} bytes is not a multiple of the stride {stride}")]
    Length {
        /// Bytes of point data.
        bytes: usize,
        /// The stride \[bytes\].
        stride: usize,
    },
}

/// Encode a frame as a `foxglove.PointCloud`.
pub fn encode_frame(h: &FrameHeader, elements: &[Element]) -> Vec<u8> {
    use foxglove::schemas::{
        packed_element_field::NumericType, PackedElementField, PointCloud, Pose, Quaternion,
        Timestamp, Vector3,
    };
    let mut data = Vec::with_capacity(elements.len() * 24);
    for e in elements {
        for x in e.pos.iter().chain(&e.vel) {
            data.extend_from_slice(&x.to_le_bytes());
        }
    }
    let fields = ["x", "y", "z", "vx", "vy", "vz"]
        .iter()
        .enumerate()
        .map(|(k, n)| PackedElementField {
            name: n.to_string(),
            offset: 4 * k as u32,
            r#type: NumericType::Float32 as i32,
        })
        .collect();
    let secs = h.time.max(0.0);
    let pc = PointCloud {
        timestamp: Some(Timestamp::new(
            secs.floor() as u32,
            ((secs.fract()) * 1e9) as u32,
        )),
        frame_id: "plate".into(),
        pose: Some(Pose {
            position: Some(Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            }),
            orientation: Some(Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            }),
        }),
        point_stride: 24,
        fields,
        data: data.into(),
    };
    let mut out = Vec::with_capacity(elements.len() * 24 + 128);
    pc.encode(&mut out).expect("a Vec grows");
    out
}

/// Decode a `foxglove.PointCloud` frame into (time, elements) with x..vz; ids are the order.
pub fn decode_frame(data: &[u8]) -> Result<(f64, Vec<Element>), DecodeError> {
    use foxglove::Decode;
    let pc = foxglove::schemas::PointCloud::decode(data)
        .map_err(|e| DecodeError::Protobuf(Box::new(e)))?;
    let stride = pc.point_stride as usize;
    let names: Vec<&str> = pc.fields.iter().map(|f| f.name.as_str()).collect();
    if names != FIELDS || stride != 24 {
        return Err(DecodeError::Layout {
            fields: names.iter().map(|n| n.to_string()).collect(),
            stride,
        });
    }
    if pc.data.len() % stride != 0 {
        return Err(DecodeError::Length {
            bytes: pc.data.len(),
            stride,
        });
    }
    let t = pc.timestamp.map_or(0.0, |t| t.total_nanos() as f64 / 1e9);
    let f = |b: &[u8], k: usize| f32::from_le_bytes(b[4 * k..4 * k + 4].try_into().expect("4"));
    let els = pc
        .data
        .chunks_exact(stride)
        .enumerate()
        .map(|(i, b)| {
            let vel = [f(b, 3), f(b, 4), f(b, 5)];
            Element {
                pos: [f(b, 0), f(b, 1), f(b, 2)],
                vel,
                id: i as u32,
                speed: (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]).sqrt(),
            }
        })
        .collect();
    Ok((t, els))
}
