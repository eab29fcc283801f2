//! Particle snapshots as a LAMMPS-style text dump, one file per frame
//! (`particles_NNNNNN.dump`): the format LIGGGHTS and LAMMPS write (`dump custom` with
//! `dump_modify time yes`), which OVITO opens as a series (`particles_*.dump`) with its own
//! property names, and which LIGGGHTS's and LAMMPS's post-processing tools and many
//! researchers' scripts read.
//!
//! Each frame holds the step, the time [s], the box with its boundaries (`pp` periodic,
//! `ff` fixed) and one line per particle: `id type x y z vx vy vz fx fy fz omegax omegay
//! omegaz radius mass` in SI units, `type` by name (`bed`, `wall`, `intruder`), which OVITO
//! makes named particle types. OVITO maps the columns to `Particle Identifier`, `Particle
//! Type`, `Position`, `Velocity`, `Force`, `Angular Velocity`, `Radius` and `Mass`.

use std::fmt::Write as _;
use std::path::Path;

use segforce_engine::System;

use crate::vtk::particle_types;
use crate::{write_atomically, SamplerError};

/// Writes all particles of `system` to `path` (atomically) as one LAMMPS dump frame;
/// `intruders` are the ids of the intruders.
pub fn write_dump(path: &Path, system: &System, intruders: &[u32]) -> Result<(), SamplerError> {
    let p = &system.particles;
    let domain = &system.domain;
    let boundary = |axis: usize| if domain.periodic[axis] { "pp" } else { "ff" };
    let mut out = String::with_capacity(200 * p.len() + 400);
    let _ = write!(
        out,
        "ITEM: TIMESTEP\n{}\nITEM: TIME\n{:e}\nITEM: NUMBER OF ATOMS\n{}\n\
         ITEM: BOX BOUNDS {} {} {}\n{:e} {:e}\n{:e} {:e}\n{:e} {:e}\n\
         ITEM: ATOMS id type x y z vx vy vz fx fy fz omegax omegay omegaz radius mass\n",
        system.step,
        system.time(),
        p.len(),
        boundary(0),
        boundary(1),
        boundary(2),
        domain.lo.x,
        domain.hi.x,
        domain.lo.y,
        domain.hi.y,
        domain.lo.z,
        domain.hi.z,
    );
    for (i, kind) in particle_types(system, intruders).into_iter().enumerate() {
        let (x, v, f, w) = (
            p.position[i],
            p.velocity[i],
            p.force[i],
            p.angular_velocity[i],
        );
        let _ = writeln!(
            out,
            "{} {} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}",
            p.id[i],
            kind.name(),
            x.x,
            x.y,
            x.z,
            v.x,
            v.y,
            v.z,
            f.x,
            f.y,
            f.z,
            w.x,
            w.y,
            w.z,
            p.radius[i],
            p.mass[i],
        );
    }
    write_atomically(path, out.as_bytes())
}
