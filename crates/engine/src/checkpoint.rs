//! Checkpoints: the physical state of a [`System`] and a caller's payload, written
//! atomically, with a checksum, in a versioned format that does not follow the neighbour list's in-memory
//! layout (docs/checkpoint.md).
//!
//! What is saved: the particles (in the order of the last neighbour build), the walls, the
//! domain, the contact model, gravity, the time step and step count, the neighbour and guard
//! settings; and of the neighbour list only what rebuilding it exactly needs: the positions
//! and reference-flow velocities at its last build, its age, build count and reach, and
//! every listed pair by the ids of its two particles, with its contact history, its force
//! at the last evaluation and whether it touched, in the order the force loop visits the
//! pairs (each particle's pairs in the order it sums them). Reading rebuilds the list from
//! the build positions and lays those pairs back into it, so that a resumed run continues
//! bitwise, and a checkpoint written by one build resumes in a later one whose list is laid
//! out differently.

use crate::body::RigidBody;
use crate::contact::{ContactHistory, ContactModel};
use crate::domain::Domain;
use crate::error::EngineError;
use crate::neighbor::{cell_count, NeighborSettings, PairLoad, INDEX_MASK, TOUCHING};
use crate::particles::Particles;
use crate::system::{Guards, System};
use crate::workers::{chunk_range, CHUNK};
use crate::Vec3;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"SEGFCKPT";
/// Format version; a checkpoint of another version is refused, not misread. It changes
/// with the physical state a [`System`] holds, and with which pairs the list holds (the
/// saved pairs are checked against a rebuild; 17: a large sphere's pairs are listed out to
/// a wider skin), not with the list's layout.
pub const CHECKPOINT_VERSION: u32 = 17;

/// The largest neighbour grid a checkpoint may ask for (4 bytes a cell: 400 MB).
const MAX_CELLS: f64 = 1e8;

/// The saved form of a [`System`].
#[derive(Serialize, Deserialize)]
struct SavedSystem {
    /// Every particle's state, in the order of the last neighbour build.
    particles: Particles,
    bodies: Vec<RigidBody>,
    domain: Domain,
    contact: ContactModel,
    gravity: Vec3,
    dt: f64,
    step: u64,
    neighbor_settings: NeighborSettings,
    guards: Guards,
    /// `None` before the first step has built a list.
    list: Option<SavedList>,
}

/// What rebuilding the neighbour list exactly needs.
#[derive(Serialize, Deserialize)]
struct SavedList {
    /// Positions at the last build [m], one per particle.
    build_position: Vec<Vec3>,
    /// Reference-flow velocity at each particle's build height [m/s].
    build_flow_velocity: Vec<f64>,
    /// Time since the build [s], number of builds, how far any pair may have closed in
    /// since the build [m], and the reference flow's Lipschitz constant at the build [1/s].
    age: f64,
    builds: u64,
    reach: f64,
    build_lipschitz: f64,
    /// Every listed pair, in the order the force loop visits them.
    pairs: Vec<SavedPair>,
}

/// One listed pair, by the ids of its particles; `owner` is the one that evaluates it.
#[derive(Serialize, Deserialize)]
struct SavedPair {
    owner: u32,
    other: u32,
    /// In contact at the last evaluation.
    touching: bool,
    /// In contact when the list was built (looked at whatever its build gap).
    touching_at_build: bool,
    /// Contact history seen from the owner (the tangential displacement ξ [m], after what
    /// the normal law keeps).
    history: ContactHistory,
    /// Force on the owner [N] and torque on the other [N m] at the last evaluation.
    load: PairLoad,
}

impl SavedSystem {
    fn of(system: &System) -> SavedSystem {
        let list = &system.neighbors;
        let n = system.particles.len();
        let saved_list = (list.offsets.len() == n + 1).then(|| {
            let id = &system.particles.id;
            let mut pairs = Vec::with_capacity(list.entries.len());
            for c in 0..n.div_ceil(CHUNK) {
                let particles = chunk_range(c, n);
                let base = list.offsets[particles.start] as usize;
                let end = list.offsets[particles.end] as usize;
                for &e in &list.visit_order[base..end] {
                    let k = base + e as usize;
                    let owner = particles.start + list.entry_owner[k] as usize;
                    let entry = list.entries[k];
                    pairs.push(SavedPair {
                        owner: id[owner],
                        other: id[(entry & INDEX_MASK) as usize],
                        touching: entry & TOUCHING != 0,
                        touching_at_build: list.build_gap[k] == f32::NEG_INFINITY,
                        history: list.history[k],
                        load: list.pair_load[k],
                    });
                }
            }
            SavedList {
                build_position: list.build_position.clone(),
                build_flow_velocity: list.build_flow_velocity.clone(),
                age: list.age,
                builds: list.builds,
                reach: list.reach,
                build_lipschitz: list.build_lipschitz,
                pairs,
            }
        });
        SavedSystem {
            particles: system.particles.clone(),
            bodies: system.bodies.clone(),
            domain: system.domain.clone(),
            contact: system.contact.clone(),
            gravity: system.gravity,
            dt: system.dt,
            step: system.step,
            neighbor_settings: system.neighbor_settings.clone(),
            guards: system.guards.clone(),
            list: saved_list,
        }
    }

    /// Refuses a state that cannot be a system's: arrays of different lengths, repeated
    /// ids, a material table of the wrong size, a box that is not one, or a neighbour grid
    /// too large to allocate.
    fn check(&self) -> Result<(), String> {
        let p = &self.particles;
        let n = p.id.len();
        let lengths = [
            ("position", p.position.len()),
            ("velocity", p.velocity.len()),
            ("angular_velocity", p.angular_velocity.len()),
            ("force", p.force.len()),
            ("torque", p.torque.len()),
            ("radius", p.radius.len()),
            ("mass", p.mass.len()),
            ("inv_mass", p.inv_mass.len()),
            ("inv_inertia", p.inv_inertia.len()),
            ("material", p.material.len()),
            ("body", p.body.len()),
        ]
        .into_iter()
        .chain(self.list.iter().flat_map(|l| {
            [
                ("build_position", l.build_position.len()),
                ("build_flow_velocity", l.build_flow_velocity.len()),
            ]
        }));
        for (name, len) in lengths {
            if len != n {
                return Err(format!("{len} values of {name} for {n} particles"));
            }
        }
        let mut ids = p.id.clone();
        ids.sort_unstable();
        if let Some(pair) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("particle id {} appears twice", pair[0]));
        }
        let materials = self.contact.materials.len();
        if self.contact.pairs.len() != materials * materials {
            return Err(format!(
                "{} material pairs for {materials} materials",
                self.contact.pairs.len()
            ));
        }
        let (lo, hi) = (self.domain.lo, self.domain.hi);
        if !(lo.is_finite() && hi.is_finite() && (hi - lo).min_element() > 0.0) {
            return Err(format!("the box from {lo} to {hi} is not one"));
        }
        let cells = cell_count(p, &self.domain, self.neighbor_settings.skin);
        if cells.is_nan() || cells > MAX_CELLS {
            return Err(format!(
                "its neighbour grid would have {cells:.3e} cells (at most {MAX_CELLS:.0e})"
            ));
        }
        Ok(())
    }

    /// The system, its neighbour list rebuilt from the build positions with the saved pairs
    /// laid back in; `Err` with the reason where the pairs do not fit that list.
    fn restore(self) -> Result<System, String> {
        self.check()?;
        let mut particles = self.particles;
        let current = match &self.list {
            Some(list) if list.build_position.len() == particles.len() => Some(std::mem::replace(
                &mut particles.position,
                list.build_position.clone(),
            )),
            Some(_) => return Err("build positions and particles differ in number".into()),
            None => None,
        };
        let ids = particles.id.clone();
        let mut system = System::new(
            particles,
            self.bodies,
            self.domain,
            self.contact,
            self.gravity,
            self.dt,
            self.neighbor_settings,
        )
        .map_err(|e| e.to_string())?;
        system.step = self.step;
        system.guards = self.guards;
        let (Some(saved), Some(current)) = (self.list, current) else {
            return Ok(system);
        };
        system.rebuild_neighbors();
        if system.particles.id != ids {
            return Err(
                "the particles are not in the order this segforce's neighbour build puts \
                 them in (written by a segforce that bins them otherwise, or damaged)"
                    .into(),
            );
        }
        let n = system.particles.len();
        let list = &mut system.neighbors;
        if saved.pairs.len() != list.entries.len() {
            return Err(format!(
                "{} saved pairs, but the list rebuilt from the build positions has {}",
                saved.pairs.len(),
                list.entries.len()
            ));
        }
        let mut by_id: Vec<(u32, usize)> = ids.iter().copied().zip(0..).collect();
        by_id.sort_unstable();
        let index_of = |id: u32| {
            by_id
                .binary_search_by_key(&id, |&(id, _)| id)
                .map(|k| by_id[k].1)
                .map_err(|_| format!("a saved pair names particle id {id}, which is not there"))
        };
        let mut placed = vec![false; list.entries.len()];
        let mut filled = vec![0usize; n.div_ceil(CHUNK)];
        for pair in &saved.pairs {
            let (i, j) = (index_of(pair.owner)?, index_of(pair.other)?);
            let k = (list.offsets[i] as usize..list.offsets[i + 1] as usize)
                .find(|&k| (list.entries[k] & INDEX_MASK) as usize == j && !placed[k])
                .ok_or_else(|| {
                    format!(
                        "the saved pair of ids {} and {} is not in the list rebuilt from the build positions",
                        pair.owner, pair.other
                    )
                })?;
            placed[k] = true;
            if pair.touching {
                list.entries[k] |= TOUCHING;
            }
            if pair.touching_at_build {
                list.build_gap[k] = f32::NEG_INFINITY;
            }
            list.history[k] = pair.history;
            list.pair_load[k] = pair.load;
            let c = i / CHUNK;
            let base = list.offsets[chunk_range(c, n).start] as usize;
            list.visit_order[base + filled[c]] = (k - base) as u32;
            filled[c] += 1;
        }
        list.build_flow_velocity = saved.build_flow_velocity;
        list.age = saved.age;
        list.builds = saved.builds;
        list.reach = saved.reach;
        list.build_lipschitz = saved.build_lipschitz;
        system.particles.position = current;
        Ok(system)
    }
}

fn io_error(path: &Path, source: std::io::Error) -> EngineError {
    EngineError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Writes `system` and a caller's payload (e.g. sampler state) to `path` via a temporary
/// file beside it (`.NAME.PID.tmp`, created new, removed on failure) and a rename, so a kill
/// never leaves a half-written checkpoint and no file of anyone else's is touched.
pub fn write_checkpoint(path: &Path, system: &System, payload: &[u8]) -> Result<(), EngineError> {
    let body = postcard::to_allocvec(&(SavedSystem::of(system), payload)).map_err(|e| {
        EngineError::Checkpoint {
            path: path.display().to_string(),
            reason: e.to_string(),
        }
    })?;
    let name = path
        .file_name()
        .map_or("checkpoint".into(), |n| n.to_string_lossy());
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let written = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .and_then(|mut file| {
            file.write_all(&checkpoint_header(&body))?;
            file.write_all(&body)?;
            file.sync_all()
        });
    if let Err(e) = written {
        // create_new failed on someone else's file: leave it, and name it; else remove our
        // partial one, and name the checkpoint that was not written (a full disk, a quota).
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            return Err(io_error(&tmp, e));
        }
        let _ = std::fs::remove_file(&tmp);
        return Err(io_error(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_error(path, e)
    })
}

/// What precedes a checkpoint's `body`: the magic, the format version and the body's
/// SHA-256.
pub fn checkpoint_header(body: &[u8]) -> Vec<u8> {
    let mut header = MAGIC.to_vec();
    header.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
    header.extend_from_slice(&Sha256::digest(body));
    header
}

/// Reads a checkpoint written by [`write_checkpoint`]: the system and the payload.
pub fn read_checkpoint(path: &Path) -> Result<(System, Vec<u8>), EngineError> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| io_error(path, e))?;
    decode_checkpoint(&bytes, &path.display().to_string())
}

/// The system and the payload of a checkpoint's bytes; `source` names it in errors.
pub fn decode_checkpoint(bytes: &[u8], source: &str) -> Result<(System, Vec<u8>), EngineError> {
    let bad = |reason: String| EngineError::Checkpoint {
        path: source.to_string(),
        reason,
    };
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(bad("not a segforce checkpoint".into()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != CHECKPOINT_VERSION {
        return Err(bad(format!(
            "format version {version}, this segforce reads version {CHECKPOINT_VERSION}"
        )));
    }
    // The SHA-256 of the body follows the version: a damaged file is refused, not resumed.
    let Some((checksum, body)) = bytes[12..].split_at_checked(32) else {
        return Err(bad("corrupt: cut short before its checksum".into()));
    };
    if Sha256::digest(body).as_slice() != checksum {
        return Err(bad(
            "corrupt: its checksum does not match its contents (damaged or cut short)".into(),
        ));
    }
    let (saved, payload): (SavedSystem, Vec<u8>) =
        postcard::from_bytes(body).map_err(|e| bad(format!("corrupt: {e}")))?;
    let system = saved
        .restore()
        .map_err(|reason| bad(format!("corrupt: {reason}")))?;
    Ok((system, payload))
}
