//! Particle snapshots as VTK XML UnstructuredGrid files (`.vtu`), one VTK_VERTEX cell per
//! particle, for ParaView or OVITO (render the points as spheres scaled by `radius`).

use std::fmt::Write as _;
use std::path::Path;

use segforce_engine::{System, Vec3};

use crate::{write_atomically, SamplerError};

/// VTK's cell type code of a single point.
const VTK_VERTEX: u8 = 1;

/// How the data arrays are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VtuEncoding {
    /// Numbers as text: readable, about three times larger.
    Ascii,
    /// VTK's inline `binary` format: little-endian raw arrays, each preceded by its byte
    /// count as a `UInt32`, base64-encoded together.
    Base64,
}

/// The `type` point-data value of a particle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(i32)]
pub enum ParticleType {
    Free = 0,
    Wall = 1,
    Intruder = 2,
}

/// One DataArray's values.
enum Values {
    F64(Vec<f64>),
    I32(Vec<i32>),
    U32(Vec<u32>),
    U8(Vec<u8>),
}

impl Values {
    fn vtk_type(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::I32(_) => "Int32",
            Values::U32(_) => "UInt32",
            Values::U8(_) => "UInt8",
        }
    }

    fn len(&self) -> usize {
        match self {
            Values::F64(v) => v.len(),
            Values::I32(v) => v.len(),
            Values::U32(v) => v.len(),
            Values::U8(v) => v.len(),
        }
    }

    fn text(&self) -> String {
        fn join<T: ToString>(v: &[T]) -> String {
            v.iter().map(T::to_string).collect::<Vec<_>>().join(" ")
        }
        match self {
            Values::F64(v) => join(v),
            Values::I32(v) => join(v),
            Values::U32(v) => join(v),
            Values::U8(v) => join(v),
        }
    }

    fn bytes(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.clone(),
        }
    }
}

fn vectors(v: &[Vec3]) -> Values {
    Values::F64(v.iter().flat_map(|x| x.to_array()).collect())
}

/// Appends one `<DataArray>` element.
fn data_array(
    out: &mut String,
    name: &str,
    components: usize,
    values: &Values,
    encoding: VtuEncoding,
) {
    let (format, body) = match encoding {
        VtuEncoding::Ascii => ("ascii", values.text()),
        VtuEncoding::Base64 => {
            let data = values.bytes();
            let length = u32::try_from(data.len()).expect("array under 4 GiB");
            let mut block = length.to_le_bytes().to_vec();
            block.extend(data);
            ("binary", base64(&block))
        }
    };
    let _ = writeln!(
        out,
        r#"<DataArray type="{}" Name="{name}" NumberOfComponents="{components}" NumberOfTuples="{}" format="{format}">"#,
        values.vtk_type(),
        values.len() / components
    );
    out.push_str(&body);
    out.push_str("\n</DataArray>\n");
}

/// Standard base64 (RFC 4648) with padding.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Writes all particles of `system` to `path` (atomically), with point data `radius` [m],
/// `velocity` [m/s], `angular_velocity` [rad/s], `force` [N] (contacts plus the flow's
/// forces of the last step), `type` ([`ParticleType`]: 0 free, 1 wall, 2 the particles whose
/// ids are in `intruders`) and the stable `id`. The time is stored as the field `TimeValue`.
pub fn write_vtu(
    path: &Path,
    system: &System,
    intruders: &[u32],
    encoding: VtuEncoding,
) -> Result<(), SamplerError> {
    let p = &system.particles;
    let n = p.len();
    let kind: Vec<i32> = (0..n)
        .map(|i| {
            let kind = if intruders.contains(&p.id[i]) {
                ParticleType::Intruder
            } else if p.is_free(i) {
                ParticleType::Free
            } else {
                ParticleType::Wall
            };
            kind as i32
        })
        .collect();
    let mut out = String::new();
    out.push_str(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt32\">\n<UnstructuredGrid>\n<FieldData>\n",
    );
    data_array(
        &mut out,
        "TimeValue",
        1,
        &Values::F64(vec![system.time()]),
        encoding,
    );
    let _ = writeln!(
        out,
        "</FieldData>\n<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">\n<PointData Scalars=\"type\" Vectors=\"velocity\">"
    );
    data_array(
        &mut out,
        "radius",
        1,
        &Values::F64(p.radius.clone()),
        encoding,
    );
    data_array(&mut out, "velocity", 3, &vectors(&p.velocity), encoding);
    data_array(
        &mut out,
        "angular_velocity",
        3,
        &vectors(&p.angular_velocity),
        encoding,
    );
    data_array(&mut out, "force", 3, &vectors(&p.force), encoding);
    data_array(&mut out, "type", 1, &Values::I32(kind), encoding);
    data_array(&mut out, "id", 1, &Values::U32(p.id.clone()), encoding);
    out.push_str("</PointData>\n<Points>\n");
    data_array(&mut out, "Points", 3, &vectors(&p.position), encoding);
    out.push_str("</Points>\n<Cells>\n");
    let count = u32::try_from(n).expect("particle count fits u32");
    data_array(
        &mut out,
        "connectivity",
        1,
        &Values::U32((0..count).collect()),
        encoding,
    );
    data_array(
        &mut out,
        "offsets",
        1,
        &Values::U32((1..=count).collect()),
        encoding,
    );
    data_array(
        &mut out,
        "types",
        1,
        &Values::U8(vec![VTK_VERTEX; n]),
        encoding,
    );
    out.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomically(path, out.as_bytes())
}
