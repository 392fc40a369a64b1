//! Neural models on burn: each a config, a module and its forward passes
//! (no file I/O), plus [`weights`], the one way their parameters are stored,
//! and [`train`], the training loop every model uses. [`fused`] holds the
//! gesture network's fused CPU layers (burn operations with their own
//! backward), [`lstm_kernel`] their arithmetic on plain slices.

pub mod activation;
pub mod bilstm;
pub mod dae;
pub mod fgd;
pub mod flow;
pub mod fused;
#[cfg(test)]
mod gradient_check;
pub mod log_table;
pub mod lstm;
pub mod lstm_kernel;
pub mod train;
pub mod weights;

/// A tensor's values as f32, whatever float type the backend used.
pub fn floats(data: burn::tensor::TensorData) -> Vec<f32> {
    data.convert::<f32>()
        .try_into_vec::<f32>()
        .expect("converted to f32")
}

/// The burn device models run on: burn-ndarray on the CPU in the default
/// build (no other backend, so nothing downloads at build time). A build
/// with the `wgpu` or `cuda` feature gets burn's default device, that GPU
/// (`BURN_DEVICE=ndarray` picks the CPU again); its results are not
/// byte-identical between runs.
pub fn cpu() -> burn::tensor::Device {
    burn::tensor::Device::default()
}

/// Keep freed memory in the process instead of returning it to the OS.
///
/// A training step allocates and frees the same few hundred-kilobyte
/// tensors over and over; glibc serves blocks that large with mmap and
/// gives them back on free, so every step paid for fresh page faults
/// (14% of a DAE step in the kernel). Raising the mmap and trim thresholds
/// keeps them in the heap: the DAE step ran about 15% faster (`make bench`).
/// Call once at process start; a no-op off glibc.
pub fn keep_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets allocator parameters; called before threads start.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 512 << 20);
    }
}
