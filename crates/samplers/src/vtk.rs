//! Particle snapshots for ParaView and OVITO, in VTK's XML formats:
//!
//! - `particles_NNNNNN.vtp`: PolyData, one vertex per particle, with its `id`, `type`,
//!   `radius`, `diameter`, `mass`, `velocity`, `angular_velocity` and `force`;
//! - `cell.vtu`: the periodic box as one hexahedron (OVITO takes the simulation cell from its
//!   bounding box; ParaView draws it);
//! - `frame_NNNNNN.vtm`: a multiblock of the two, one per snapshot;
//! - `particles.pvd`: the collection of the frames with their times, the time series both
//!   programs open.
//!
//! OVITO's particle reader shapes the `.vtp`: positions in an array named `points`, no
//! `FieldData` before the piece (it then skips the file), the `NumberOfVerts` attribute, a
//! `header_type` stated. The time is in the `.pvd`, not the `.vtp`.

use std::fmt::Write as _;
use std::path::Path;

use segforce_engine::{Domain, System, Vec3};

use crate::{write_atomically, SamplerError};

/// VTK's cell type code of a hexahedron.
const VTK_HEXAHEDRON: u8 = 12;

/// How the data arrays are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VtkEncoding {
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

impl ParticleType {
    /// Every type, in the order of its value.
    pub const ALL: [ParticleType; 3] = [
        ParticleType::Free,
        ParticleType::Wall,
        ParticleType::Intruder,
    ];

    /// Its name, as the files say it.
    pub fn name(self) -> &'static str {
        match self {
            ParticleType::Free => "bed",
            ParticleType::Wall => "wall",
            ParticleType::Intruder => "intruder",
        }
    }
}

/// The names of the types, as every `.vtp` states them in a comment and the `.pvd` in a
/// comment too (neither VTK's nor OVITO's reader takes names from the file's data).
fn type_names() -> String {
    ParticleType::ALL
        .iter()
        .map(|t| format!("{} = {}", *t as i32, t.name()))
        .collect::<Vec<_>>()
        .join(", ")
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
    encoding: VtkEncoding,
) {
    let (format, body) = match encoding {
        VtkEncoding::Ascii => ("ascii", values.text()),
        VtkEncoding::Base64 => {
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

/// The type of each particle of `system`; `intruders` are the intruders' ids.
pub(crate) fn particle_types(system: &System, intruders: &[u32]) -> Vec<ParticleType> {
    let p = &system.particles;
    (0..p.len())
        .map(|i| {
            if intruders.contains(&p.id[i]) {
                ParticleType::Intruder
            } else if p.is_free(i) {
                ParticleType::Free
            } else {
                ParticleType::Wall
            }
        })
        .collect()
}

/// Writes all particles of `system` to `path` (atomically) as PolyData, with point data
/// `id` (stable), `type` ([`ParticleType`]: 0 bed, 1 wall, 2 the particles whose ids are in
/// `intruders`), `radius` and `diameter` [m], `mass` [kg], `velocity` [m/s],
/// `angular_velocity` [rad/s] and `force` [N] (contacts plus the flow's forces of the last
/// step).
pub fn write_vtp(
    path: &Path,
    system: &System,
    intruders: &[u32],
    encoding: VtkEncoding,
) -> Result<(), SamplerError> {
    let p = &system.particles;
    let n = p.len();
    let kind: Vec<i32> = particle_types(system, intruders)
        .into_iter()
        .map(|kind| kind as i32)
        .collect();
    let mut out = String::new();
    let _ = write!(
        out,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt32\">\n<!-- segforce particles at \
         t = {:e} s; type: {} -->\n<PolyData>\n\
         <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n<PointData Scalars=\"type\" Vectors=\"velocity\">\n",
        system.time(),
        type_names()
    );
    data_array(&mut out, "id", 1, &Values::U32(p.id.clone()), encoding);
    data_array(&mut out, "type", 1, &Values::I32(kind), encoding);
    data_array(
        &mut out,
        "radius",
        1,
        &Values::F64(p.radius.clone()),
        encoding,
    );
    data_array(
        &mut out,
        "diameter",
        1,
        &Values::F64(p.radius.iter().map(|r| 2.0 * r).collect()),
        encoding,
    );
    data_array(&mut out, "mass", 1, &Values::F64(p.mass.clone()), encoding);
    data_array(&mut out, "velocity", 3, &vectors(&p.velocity), encoding);
    data_array(
        &mut out,
        "angular_velocity",
        3,
        &vectors(&p.angular_velocity),
        encoding,
    );
    data_array(&mut out, "force", 3, &vectors(&p.force), encoding);
    out.push_str("</PointData>\n<Points>\n");
    data_array(&mut out, "points", 3, &vectors(&p.position), encoding);
    out.push_str("</Points>\n<Verts>\n");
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
    out.push_str("</Verts>\n</Piece>\n</PolyData>\n</VTKFile>\n");
    write_atomically(path, out.as_bytes())
}

/// Writes the box of `domain` to `path` (atomically) as an UnstructuredGrid of one
/// hexahedron, with the field `periodic` (1 for each periodic axis): OVITO takes the
/// simulation cell from its bounding box (as non-periodic: its reader sets no flags).
pub fn write_cell(path: &Path, domain: &Domain) -> Result<(), SamplerError> {
    let (lo, hi) = (domain.lo, domain.hi);
    let corners: Vec<f64> = [
        (0, 0, 0),
        (1, 0, 0),
        (1, 1, 0),
        (0, 1, 0),
        (0, 0, 1),
        (1, 0, 1),
        (1, 1, 1),
        (0, 1, 1),
    ]
    .iter()
    .flat_map(|&(a, b, c)| {
        [
            if a == 0 { lo.x } else { hi.x },
            if b == 0 { lo.y } else { hi.y },
            if c == 0 { lo.z } else { hi.z },
        ]
    })
    .collect();
    let encoding = VtkEncoding::Ascii;
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt32\">\n<UnstructuredGrid>\n\
         <Piece NumberOfPoints=\"8\" NumberOfCells=\"1\">\n<CellData>\n",
    );
    data_array(
        &mut out,
        "periodic",
        3,
        &Values::I32(domain.periodic.iter().map(|&p| i32::from(p)).collect()),
        encoding,
    );
    out.push_str("</CellData>\n<Points>\n");
    data_array(&mut out, "points", 3, &Values::F64(corners), encoding);
    out.push_str("</Points>\n<Cells>\n");
    data_array(
        &mut out,
        "connectivity",
        1,
        &Values::U32((0..8).collect()),
        encoding,
    );
    data_array(&mut out, "offsets", 1, &Values::U32(vec![8]), encoding);
    data_array(
        &mut out,
        "types",
        1,
        &Values::U8(vec![VTK_HEXAHEDRON]),
        encoding,
    );
    out.push_str("</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomically(path, out.as_bytes())
}

/// Writes a multiblock (`.vtm`) of the files `blocks` (relative to its folder) to `path`.
pub fn write_frame(path: &Path, blocks: &[&str]) -> Result<(), SamplerError> {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\" \
         byte_order=\"LittleEndian\" header_type=\"UInt32\">\n<vtkMultiBlockDataSet>\n",
    );
    for (index, file) in blocks.iter().enumerate() {
        let name = file
            .split('_')
            .next()
            .unwrap_or(file)
            .trim_end_matches(".vtu");
        let _ = writeln!(
            out,
            "<DataSet index=\"{index}\" name=\"{name}\" file=\"{file}\"/>"
        );
    }
    out.push_str("</vtkMultiBlockDataSet>\n</VTKFile>\n");
    write_atomically(path, out.as_bytes())
}

/// Writes the collection (`.pvd`) of `frames`, `(time [s], file relative to its folder)`, to
/// `path` (atomically): the time series ParaView and OVITO open.
pub fn write_collection(path: &Path, frames: &[(f64, String)]) -> Result<(), SamplerError> {
    let mut out = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" \
         byte_order=\"LittleEndian\">\n<!-- segforce snapshots; type: {} -->\n<Collection>\n",
        type_names()
    );
    for (time, file) in frames {
        let _ = writeln!(
            out,
            "<DataSet timestep=\"{time:e}\" part=\"0\" file=\"{file}\"/>"
        );
    }
    out.push_str("</Collection>\n</VTKFile>\n");
    write_atomically(path, out.as_bytes())
}
