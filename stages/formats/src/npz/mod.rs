//! numpy `.npz` archives: a zip of `.npy` arrays, as `np.savez` and
//! `np.savez_compressed` write them (BEAT2's SMPL-X takes, AMASS's SMPL-H).
//!
//! The zip container is the `zip` crate's (stored and deflated members,
//! zip64). The `.npy` member format (numpy's `format.py`: the magic
//! `\x93NUMPY`, a version, a header length, then a Python dict literal with
//! `descr`, `fortran_order` and `shape`) is parsed here in [`npy`]: it is a
//! few dozen lines, and the crates that read it bring an array library with
//! them. Decoded: C-order arrays of little-endian (or byte-order-free)
//! floats (`f4`, `f8`), integers (`i1`-`i8`, `u1`-`u8`), `b1` and the string
//! types `U` (UTF-32) and `S` (bytes). Other members (pickled objects, as
//! body-model files hold, complex, big-endian, Fortran order) are kept raw,
//! byte for byte, and are an error only where a number is asked of them. A
//! truncated archive or member, or a malformed header, is an error naming the
//! member and the field.

pub mod npy;

use std::io::{Cursor, Read, Write};

use gesture_core::error::InputError;
pub use npy::{NpyArray, NpyData};

/// The arrays of one `.npz`, by key (the member name without `.npy`), in
/// the archive's order, so that a file written back keeps it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Npz {
    pub arrays: Vec<(String, NpyArray)>,
}

impl Npz {
    /// The array under `key`.
    pub fn get(&self, key: &str) -> Option<&NpyArray> {
        self.arrays.iter().find(|(k, _)| k == key).map(|(_, a)| a)
    }

    /// The array under `key`, or an error naming the key.
    pub fn require(&self, key: &str) -> Result<&NpyArray, InputError> {
        self.get(key).ok_or_else(|| {
            let keys: Vec<&str> = self.arrays.iter().map(|(k, _)| k.as_str()).collect();
            InputError::at(
                key,
                format!("missing array (the file has {})", keys.join(", ")),
            )
        })
    }

    /// Put `array` under `key`, in place of an array of that key or last.
    pub fn set(&mut self, key: &str, array: NpyArray) {
        match self.arrays.iter_mut().find(|(k, _)| k == key) {
            Some(slot) => slot.1 = array,
            None => self.arrays.push((key.to_string(), array)),
        }
    }
}

/// Read an `.npz` from its bytes. Errors name the member (`poses.npy`) and
/// what is wrong; the caller adds the file.
pub fn read(bytes: &[u8]) -> Result<Npz, InputError> {
    let mut zip = zip::ZipArchive::new(Cursor::new(bytes))
        .map_err(|e| InputError::new(format!("not a readable .npz (zip) archive: {e}")))?;
    let mut arrays = Vec::with_capacity(zip.len());
    for i in 0..zip.len() {
        let mut member = zip
            .by_index(i)
            .map_err(|e| InputError::new(format!("zip member {i}: {e}")))?;
        let name = member
            .name()
            .map_err(|e| InputError::new(format!("zip member {i}: {e}")))?
            .to_string();
        let key = name.strip_suffix(".npy").unwrap_or(&name).to_string();
        // The zip header's size, trusted no further than the archive's own.
        let mut data = Vec::with_capacity((member.size() as usize).min(bytes.len()));
        member
            .read_to_end(&mut data)
            .map_err(|e| InputError::at(name.as_str(), format!("unreadable member: {e}")))?;
        let array = npy::parse(&data).map_err(|e| prefix(e, &name))?;
        arrays.push((key, array));
    }
    Ok(Npz { arrays })
}

/// The `.npz` bytes of `npz`, every member stored (as `np.savez` writes).
pub fn write(npz: &Npz) -> Result<Vec<u8>, InputError> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(true);
    let fail = |e: &dyn std::fmt::Display| InputError::new(format!("writing the .npz: {e}"));
    for (key, array) in &npz.arrays {
        zip.start_file(format!("{key}.npy"), options)
            .map_err(|e| fail(&e))?;
        zip.write_all(&npy::to_bytes(array)).map_err(|e| fail(&e))?;
    }
    Ok(zip.finish().map_err(|e| fail(&e))?.into_inner())
}

/// `e` located inside member `name`.
fn prefix(mut e: InputError, name: &str) -> InputError {
    e.location = Some(match e.location.take() {
        Some(l) => format!("{name}: {l}"),
        None => name.to_string(),
    });
    e
}

#[cfg(test)]
mod tests;
