//! Samplers of a sheared granular bed, for the run loop to call every so many steps.
//!
//! Each sampler is a plain function of `&System` (no state, no cost between samples):
//!
//! - [`sample_intruder`]: the intruder's height, tether force, net contact force and the
//!   segregation force `F_seg(t) = k (z_i(t) − z_0) + m_i g_z` (docs/tether.md §3; paper §2.2);
//! - [`depth_profile`]: binned depth profiles after Silbert et al. (2001) and the paper's
//!   §2.3 (packing fraction, velocity, fluctuations, kinetic and contact stress);
//! - [`kernel_profile`]: the same fields coarse-grained with a Gaussian or Lucy kernel in z
//!   (Goldhirsch 2010; Weinhart et al. 2012), smooth enough to differentiate twice;
//! - [`sample_global`]: kinetic energy, contact count, wall heights and pressures;
//! - [`write_vtp`], [`write_cell`], [`write_frame`], [`write_collection`]: particle snapshots
//!   as VTK PolyData, the periodic box, each frame and the time series (`.pvd`);
//! - [`write_dump`]: the same snapshot as a LAMMPS-style dump frame (OVITO, LIGGGHTS's tools).
//!
//! The samplers that need contact forces read `System::recorded_contacts`, the touching pairs
//! of the last force evaluation with their branch vectors and forces, so they are called after
//! a completed step (`Forcing::end_of_step`). Conventions (docs/README.md §2): SI units, z up,
//! stress compressive-positive.

mod dump;
mod error;
mod global;
mod intruder;
mod kernel;
mod profile;
mod tensor;
mod vtk;

pub use dump::write_dump;
pub use error::SamplerError;
pub use global::{sample_global, GlobalSample, Walls};
pub use intruder::{sample_intruder, ContactForce, IntruderSample, Tether};
pub use kernel::{kernel_profile, Kernel};
pub use profile::{depth_profile, field_names, BinGrid, PointFields, Profile, FIELD_COUNT};
/// The engine's three-vector, re-exported for users of the samples' types.
pub use segforce_engine::Vec3;
pub use tensor::{SymmetricTensor, COMPONENTS};
pub use vtk::{write_cell, write_collection, write_frame, write_vtp, ParticleType, VtkEncoding};

use std::io::Write;
use std::path::Path;

use segforce_engine::{ContactRecord, System};

/// The contacts of the last force evaluation, each touching pair once (none before the
/// first).
fn recorded_contacts(system: &System) -> Vec<ContactRecord> {
    system.recorded_contacts().collect()
}

/// The stress a contact carries along its branch: `sym(b ⊗ f)` spread uniformly from height
/// `from` to height `to` [m], as the Irving–Kirkwood line integral has it. A contact of two
/// free particles spans the centres, `b = r_ij = x_i − x_j`, `f` the force on i, from `z_j`
/// to `z_i`; a contact of a free particle with a wall particle spans only the branch `b` from
/// the contact point to the free particle's centre (Weinhart et al. 2012), so that no stress
/// is put inside the wall; a contact of two wall particles carries none.
struct BranchStress {
    from: f64,
    to: f64,
    tensor: SymmetricTensor,
}

fn branch_stress(system: &System, c: &ContactRecord) -> Option<BranchStress> {
    let p = &system.particles;
    match (p.is_free(c.i), p.is_free(c.j)) {
        (true, true) => Some(BranchStress {
            from: p.position[c.j].z,
            to: p.position[c.i].z,
            tensor: SymmetricTensor::symmetric_outer(c.branch, c.force),
        }),
        (false, false) => None,
        (free_i, _) => {
            // The free particle `a`, its force, and the unit normal from the wall to it.
            let distance = c.branch.length();
            let (a, wall, force, normal) = if free_i {
                (c.i, c.j, c.force, c.branch / distance)
            } else {
                (c.j, c.i, -c.force, -c.branch / distance)
            };
            let overlap = p.radius[a] + p.radius[wall] - distance;
            let branch = (p.radius[a] - 0.5 * overlap) * normal;
            let za = p.position[a].z;
            Some(BranchStress {
                from: za - branch.z,
                to: za,
                tensor: SymmetricTensor::symmetric_outer(branch, force),
            })
        }
    }
}

/// `L_x L_y` [m²], the area a depth profile spans.
fn xy_area(system: &System) -> f64 {
    let l = system.domain.hi - system.domain.lo;
    l.x * l.y
}

/// Volume `4/3 π r³` of a sphere of radius `radius` [m³].
fn sphere_volume(radius: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * radius.powi(3)
}

/// Writes `bytes` to `path` atomically: into a temporary file in the same directory, flushed
/// to disk, then renamed over `path`, so that a reader (or a crash) never sees half a file.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SamplerError> {
    let io = |cause| SamplerError::Io {
        path: path.display().to_string(),
        cause,
    };
    let name = path
        .file_name()
        .ok_or_else(|| io(std::io::Error::other("not a file name")))?;
    let mut temporary_name = std::ffi::OsString::from(".");
    temporary_name.push(name);
    temporary_name.push(format!(".{}.tmp", std::process::id()));
    let temporary = path.with_file_name(temporary_name);
    let written = std::fs::File::create(&temporary).and_then(|mut file| {
        file.write_all(bytes)?;
        file.sync_all()
    });
    if let Err(error) = written.and_then(|()| std::fs::rename(&temporary, path)) {
        let _ = std::fs::remove_file(&temporary);
        return Err(io(error));
    }
    Ok(())
}
