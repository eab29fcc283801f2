//! Which instruction set the contact kernel runs on, chosen when the program runs: one
//! binary uses the widest vectors of the machine it lands on. Every kernel gives bitwise the
//! same forces (the same IEEE operations in the same order, lane by lane; no fused
//! multiply-add), so the choice changes the speed only.

use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction set the force loop is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// The target's baseline (SSE2 on x86-64): groups of four contacts in 128-bit halves.
    Baseline,
    /// AVX2 and FMA (x86-64-v3): four contacts per 256-bit vector.
    Avx2,
    /// AVX-512 F, DQ, VL and BW (x86-64-v4): eight contacts per 512-bit vector.
    Avx512,
}

impl Kernel {
    /// Every kernel, narrowest first.
    pub const ALL: [Kernel; 3] = [Kernel::Baseline, Kernel::Avx2, Kernel::Avx512];

    /// The name `SEGFORCE_KERNEL` and `--kernel` take.
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Baseline => "baseline",
            Kernel::Avx2 => "avx2",
            Kernel::Avx512 => "avx512",
        }
    }

    /// The kernel of that name.
    pub fn from_name(name: &str) -> Option<Kernel> {
        Kernel::ALL.into_iter().find(|k| k.name() == name)
    }

    /// Whether this CPU runs it.
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("bmi1")
                    && std::arch::is_x86_feature_detected!("bmi2")
                    && std::arch::is_x86_feature_detected!("lzcnt")
                    && std::arch::is_x86_feature_detected!("popcnt")
            }
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => {
                Kernel::Avx2.is_available()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                    && std::arch::is_x86_feature_detected!("avx512bw")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest kernel this CPU runs.
    pub fn best() -> Kernel {
        Kernel::ALL
            .into_iter()
            .rev()
            .find(|k| k.is_available())
            .unwrap_or(Kernel::Baseline)
    }
}

impl std::fmt::Display for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The chosen kernel's place in [`Kernel::ALL`], plus one; 0 until one is chosen.
static SELECTED: AtomicU8 = AtomicU8::new(0);

/// The kernel the force loop runs: the one [`select_kernel`] chose, else the one named by
/// the environment variable `SEGFORCE_KERNEL` where this CPU runs it, else the best.
pub fn selected() -> Kernel {
    match SELECTED.load(Ordering::Relaxed) {
        0 => {
            let chosen = std::env::var("SEGFORCE_KERNEL")
                .ok()
                .and_then(|name| Kernel::from_name(&name))
                .filter(|k| k.is_available())
                .unwrap_or_else(Kernel::best);
            store(chosen);
            chosen
        }
        k => Kernel::ALL[k as usize - 1],
    }
}

fn store(kernel: Kernel) {
    let place = Kernel::ALL.iter().position(|&k| k == kernel).unwrap_or(0);
    SELECTED.store(place as u8 + 1, Ordering::Relaxed);
}

/// Makes the force loop run `kernel` from now on, for the whole process (benchmarks and
/// tests compare kernels this way); refused, naming it, where this CPU lacks it.
pub fn select_kernel(kernel: Kernel) -> Result<(), String> {
    if !kernel.is_available() {
        return Err(format!(
            "the {kernel} kernel needs instructions this CPU lacks (it runs: {})",
            Kernel::ALL
                .into_iter()
                .filter(|k| k.is_available())
                .map(Kernel::name)
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    store(kernel);
    Ok(())
}
