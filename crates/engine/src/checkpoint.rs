//! Checkpoints: the whole [`System`] (contact history and neighbour list included), so that a
//! resumed run continues bitwise as if it had never stopped. Written atomically.

use crate::error::EngineError;
use crate::system::System;
use std::io::{Read, Write};
use std::path::Path;

const MAGIC: &[u8; 8] = b"SEGFCKPT";
/// Format version; a checkpoint of another version is refused, not misread.
pub const CHECKPOINT_VERSION: u32 = 13;

fn io_error(path: &Path, source: std::io::Error) -> EngineError {
    EngineError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Writes `system` and a caller's payload (e.g. sampler state) to `path` via a temporary
/// file and a rename, so a kill never leaves a half-written checkpoint.
pub fn write_checkpoint(path: &Path, system: &System, payload: &[u8]) -> Result<(), EngineError> {
    let tmp = path.with_extension("tmp");
    let body = bincode::serialize(&(system, payload)).map_err(|e| EngineError::Checkpoint {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    let mut file = std::fs::File::create(&tmp).map_err(|e| io_error(&tmp, e))?;
    file.write_all(MAGIC).map_err(|e| io_error(&tmp, e))?;
    file.write_all(&CHECKPOINT_VERSION.to_le_bytes())
        .map_err(|e| io_error(&tmp, e))?;
    file.write_all(&body).map_err(|e| io_error(&tmp, e))?;
    file.sync_all().map_err(|e| io_error(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io_error(path, e))
}

/// Reads a checkpoint written by [`write_checkpoint`]: the system and the payload.
pub fn read_checkpoint(path: &Path) -> Result<(System, Vec<u8>), EngineError> {
    let bad = |reason: String| EngineError::Checkpoint {
        path: path.display().to_string(),
        reason,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| io_error(path, e))?;
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(bad("not a segforce checkpoint".into()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != CHECKPOINT_VERSION {
        return Err(bad(format!(
            "format version {version}, this segforce reads version {CHECKPOINT_VERSION}"
        )));
    }
    bincode::deserialize(&bytes[12..]).map_err(|e| bad(format!("corrupt: {e}")))
}
