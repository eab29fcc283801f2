//! The checkpoint reader on any bytes: a system and a run state, or an error, never a panic
//! or an unbounded allocation. The first byte chooses the input: 0 takes the rest as a whole
//! file; otherwise the rest is a body framed with a valid header and checksum, so that the
//! decoder behind the checksum is reached.
#![no_main]

use libfuzzer_sys::fuzz_target;
use segforce_engine::{checkpoint_header, decode_checkpoint};

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let bytes = if mode == 0 {
        rest.to_vec()
    } else {
        let mut framed = checkpoint_header(rest);
        framed.extend_from_slice(rest);
        framed
    };
    if let Ok((system, payload)) = decode_checkpoint(&bytes, "fuzz input") {
        assert_eq!(system.particles.len(), system.particles.position.len());
        let _ = postcard::from_bytes::<segforce_run::RunState>(&payload);
    }
});
