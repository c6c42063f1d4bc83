//! Packing an FMU: a ZIP archive (stored entries, CRC-32 checked by every unzipper) holding
//! `modelDescription.xml`, `binaries/<platform>/scmflow.so` and `resources/scenario.toml`.

use super::xml::{model_description, FmiVersion};
use crate::scenario::Scenario;
use std::path::Path;

/// CRC-32 (IEEE 802.3, reflected), as ZIP wants it.
pub fn crc32(data: &[u8]) -> u32 {
    let mut table = [0u32; 256];
    for (n, t) in table.iter_mut().enumerate() {
        let mut c = n as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
        *t = c;
    }
    let mut c = !0u32;
    for b in data {
        c = table[((c ^ *b as u32) & 0xff) as usize] ^ (c >> 8);
    }
    !c
}

/// A ZIP archive of stored (uncompressed) entries.
pub fn zip(entries: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut central = Vec::new();
    // 1980-01-01 00:00 in DOS format: reproducible archives.
    let (time, date): (u16, u16) = (0, (1 << 5) | 1);
    for (name, data) in entries {
        let crc = crc32(data);
        let offset = out.len() as u32;
        let n = name.as_bytes();
        let size = data.len() as u32;
        let header = |sig: u32, central: bool| {
            let mut h = Vec::new();
            h.extend_from_slice(&sig.to_le_bytes());
            if central {
                h.extend_from_slice(&20u16.to_le_bytes()); // made by
            }
            h.extend_from_slice(&20u16.to_le_bytes()); // needed
            h.extend_from_slice(&0u16.to_le_bytes()); // flags
            h.extend_from_slice(&0u16.to_le_bytes()); // stored
            h.extend_from_slice(&time.to_le_bytes());
            h.extend_from_slice(&date.to_le_bytes());
            h.extend_from_slice(&crc.to_le_bytes());
            h.extend_from_slice(&size.to_le_bytes());
            h.extend_from_slice(&size.to_le_bytes());
            h.extend_from_slice(&(n.len() as u16).to_le_bytes());
            h.extend_from_slice(&0u16.to_le_bytes()); // extra
            if central {
                h.extend_from_slice(&0u16.to_le_bytes()); // comment
                h.extend_from_slice(&0u16.to_le_bytes()); // disk
                h.extend_from_slice(&0u16.to_le_bytes()); // internal attrs
                let mode: u32 = if name.ends_with(".so") {
                    0o100755
                } else {
                    0o100644
                };
                h.extend_from_slice(&(mode << 16).to_le_bytes());
                h.extend_from_slice(&offset.to_le_bytes());
            }
            h.extend_from_slice(n);
            h
        };
        out.extend(header(0x0403_4b50, false));
        out.extend_from_slice(data);
        central.extend(header(0x0201_4b50, true));
    }
    let cd_offset = out.len() as u32;
    let cd_size = central.len() as u32;
    out.extend(central);
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    out.extend_from_slice(&cd_size.to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out
}

/// Why an FMU could not be packed.
#[derive(Debug, thiserror::Error)]
pub enum PackageError {
    /// The shared library could not be read.
    #[error("cannot read the FMU library {} (build it with `cargo build --release`, or the lean `cargo build --release --lib --no-default-features --target-dir target/fmu`)", path.display())]
    Library {
        /// The library's path.
        path: std::path::PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The scenario could not be written as TOML.
    #[error("the scenario cannot be written as TOML")]
    Toml(#[from] toml::ser::Error),
    /// The written TOML does not load back.
    #[error("the scenario's TOML does not load back")]
    Reload(#[source] crate::scenario::ScenarioError),
    /// It loads back as another scenario.
    #[error("the scenario does not survive a TOML round trip")]
    RoundTrip,
    /// No FMI platform folder for this machine.
    #[error("packing an FMU on {arch}-{os} is not supported yet")]
    Platform {
        /// The CPU architecture.
        arch: &'static str,
        /// The operating system.
        os: &'static str,
    },
}

/// The platform folder of the running machine.
fn platform(version: FmiVersion) -> Result<&'static str, PackageError> {
    match (version, std::env::consts::ARCH, std::env::consts::OS) {
        (FmiVersion::V3, "x86_64", "linux") => Ok("x86_64-linux"),
        (FmiVersion::V3, "aarch64", "linux") => Ok("aarch64-linux"),
        (FmiVersion::V2, "x86_64", "linux") => Ok("linux64"),
        (_, arch, os) => Err(PackageError::Platform { arch, os }),
    }
}

/// Build the FMU archive for `sc` from the shared library at `library`.
pub fn build_fmu(
    sc: &Scenario,
    version: FmiVersion,
    library: &Path,
) -> Result<Vec<u8>, PackageError> {
    let lib = std::fs::read(library).map_err(|source| PackageError::Library {
        path: library.to_path_buf(),
        source,
    })?;
    let text = toml::to_string(sc.config())?;
    // The resource must load to the same scenario.
    let back = Scenario::from_toml("resource", &text).map_err(PackageError::Reload)?;
    if back.config() != sc.config() {
        return Err(PackageError::RoundTrip);
    }
    let xml = model_description(sc, version, &text);
    let plat = platform(version)?;
    Ok(zip(&[
        ("modelDescription.xml".into(), xml.into_bytes()),
        (
            format!("binaries/{plat}/{}.so", super::MODEL_IDENTIFIER),
            lib,
        ),
        (
            format!("resources/{}", super::SCENARIO_RESOURCE),
            text.into_bytes(),
        ),
    ]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_standard_check_value() {
        assert_eq!(crc32(b"123456789"), 0xcbf4_3926);
    }
}
