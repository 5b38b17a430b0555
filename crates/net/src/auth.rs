//! Authenticated datagrams (wire protocol version 3): the long-term key, the nonces of the
//! handshake, the session keys and the tags.
//!
//! # The MAC
//!
//! HMAC-SHA256 (RFC 2104, FIPS 180-4; RustCrypto's `hmac` and `sha2`, pure Rust, no C or
//! assembly to build), truncated to its first 16 bytes (128 bits, the truncation NIST SP
//! 800-107 allows and RFC 4868 uses for IPsec):
//!
//! ```text
//! tag(K, m) = HMAC-SHA256(K, m)[0..16]
//!           = SHA256((K ^ opad) || SHA256((K ^ ipad) || m))[0..16]
//! ```
//!
//! `m` is the datagram's header and payload. A [`MacKey`] absorbs the key's two pads once,
//! so a tag costs the compression of `m` plus two more blocks, on the stack: no allocation.
//! Verification compares in constant time (`verify_truncated_left`).
//!
//! # Session keys
//!
//! Both ends contribute a fresh 16-byte nonce (`N_c` in the controller's handshake, `N_r` in
//! the robot's challenge); each direction has its own key:
//!
//! ```text
//! K_robot      = HMAC-SHA256(K, "ppc-wire-v3 session" || 0x01 || N_c || N_r)   (robot sends)
//! K_controller = HMAC-SHA256(K, "ppc-wire-v3 session" || 0x02 || N_c || N_r)   (controller sends)
//! ```
//!
//! so a datagram of one session never verifies in another, and a datagram reflected back to
//! its sender never verifies either.

use std::fmt;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use hmac::{Hmac, Mac};
use sha2::Sha256;

/// Length of a key \[bytes\].
pub const KEY_LEN: usize = 32;
/// Length of a handshake nonce \[bytes\].
pub const NONCE_LEN: usize = 16;
/// Length of a datagram's tag \[bytes\] (HMAC-SHA256 truncated to 128 bits).
pub const TAG_LEN: usize = 16;
/// The label of the session-key derivation.
pub const SESSION_LABEL: &[u8] = b"ppc-wire-v3 session";

/// A handshake nonce (all zero: none).
pub type Nonce = [u8; NONCE_LEN];

/// The long-term key both ends hold (a key file: 32 random bytes). Its `Debug` never prints
/// the bytes.
#[derive(Clone, PartialEq, Eq)]
pub struct Key([u8; KEY_LEN]);

impl fmt::Debug for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Key(..)")
    }
}

/// Why a key file cannot be used; every message names the file and the fix.
#[derive(Debug, thiserror::Error)]
pub enum KeyFileError {
    /// The file cannot be opened or read.
    #[error("key file {path}: {source}; make one with `ppc key new {path}`", path = .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// Readable by group or others.
    #[error("key file {path} is readable by group or others (mode {mode:04o}): run `chmod 600 {path}` (a key must be private)", path = .path.display())]
    Permissions {
        /// The file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// Not exactly [`KEY_LEN`] bytes.
    #[error("key file {path} holds {len} bytes, a key is exactly {KEY_LEN}: make one with `ppc key new FILE`", path = .path.display())]
    Length {
        /// The file.
        path: PathBuf,
        /// Its length (at most 33 is read).
        len: usize,
    },
    /// `ppc key new` never overwrites.
    #[error("key file {path} exists: a key is never overwritten; remove it first or choose another name", path = .path.display())]
    Exists {
        /// The file.
        path: PathBuf,
    },
    /// Writing a new key failed (the partial file is removed).
    #[error("writing the key file {path}: {source}", path = .path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The system's random source failed.
    #[error("the system's random source (getrandom): {0}")]
    Random(std::io::Error),
}

/// Fills `buf` from the kernel's random source (`getrandom(2)`).
pub fn random_bytes(buf: &mut [u8]) -> std::io::Result<()> {
    let mut done = 0;
    while done < buf.len() {
        match rustix::rand::getrandom(&mut buf[done..], rustix::rand::GetRandomFlags::empty()) {
            Ok(n) => done += n,
            Err(rustix::io::Errno::INTR) => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok(())
}

/// A fresh nonce, never all zero (zero means "none" on the wire).
pub fn fresh_nonce() -> std::io::Result<Nonce> {
    loop {
        let mut n = [0u8; NONCE_LEN];
        random_bytes(&mut n)?;
        if n != [0; NONCE_LEN] {
            return Ok(n);
        }
    }
}

impl Key {
    /// A key of these bytes.
    pub fn from_bytes(bytes: [u8; KEY_LEN]) -> Key {
        Key(bytes)
    }

    /// A new random key (`getrandom(2)`).
    pub fn generate() -> Result<Key, KeyFileError> {
        let mut k = [0u8; KEY_LEN];
        random_bytes(&mut k).map_err(KeyFileError::Random)?;
        Ok(Key(k))
    }

    /// Reads a key file: exactly 32 bytes, not readable by group or others (as ssh refuses a
    /// private key file that is).
    pub fn read_file(path: &Path) -> Result<Key, KeyFileError> {
        use std::os::unix::fs::MetadataExt;
        let read = |source| KeyFileError::Read {
            path: path.to_path_buf(),
            source,
        };
        let mut f = std::fs::File::open(path).map_err(read)?;
        let meta = f.metadata().map_err(read)?;
        if !meta.is_file() {
            return Err(read(std::io::Error::other("not a regular file")));
        }
        let mode = meta.mode() & 0o7777;
        if mode & 0o077 != 0 {
            return Err(KeyFileError::Permissions {
                path: path.to_path_buf(),
                mode,
            });
        }
        let mut buf = [0u8; KEY_LEN + 1];
        let mut len = 0;
        loop {
            match f.read(&mut buf[len..]) {
                Ok(0) => break,
                Ok(n) => {
                    len += n;
                    if len == buf.len() {
                        break;
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(read(e)),
            }
        }
        if len != KEY_LEN {
            return Err(KeyFileError::Length {
                path: path.to_path_buf(),
                len,
            });
        }
        let mut k = [0u8; KEY_LEN];
        k.copy_from_slice(&buf[..KEY_LEN]);
        Ok(Key(k))
    }

    /// Writes a new random key to `path` with mode 0600; refuses an existing file (never
    /// overwrites). A failed write removes the partial file.
    pub fn write_new(path: &Path) -> Result<Key, KeyFileError> {
        use std::os::unix::fs::OpenOptionsExt;
        let key = Key::generate()?;
        let mut f = match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(path)
        {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                return Err(KeyFileError::Exists {
                    path: path.to_path_buf(),
                });
            }
            Err(source) => {
                return Err(KeyFileError::Write {
                    path: path.to_path_buf(),
                    source,
                });
            }
        };
        if let Err(source) = f.write_all(&key.0).and_then(|()| f.sync_all()) {
            drop(f);
            let _ = std::fs::remove_file(path);
            return Err(KeyFileError::Write {
                path: path.to_path_buf(),
                source,
            });
        }
        Ok(key)
    }

    /// The MAC under this key itself (the controller's first handshake and the robot's
    /// refusals of it are tagged with it).
    pub fn mac(&self) -> MacKey {
        MacKey::new(&self.0)
    }
}

/// HMAC-SHA256 keyed once: [`tag`](Self::tag) and [`verify`](Self::verify) clone the keyed
/// state (on the stack) and absorb the message. Its `Debug` never prints the key.
#[derive(Clone)]
pub struct MacKey(Hmac<Sha256>);

impl fmt::Debug for MacKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("MacKey(..)")
    }
}

impl MacKey {
    /// HMAC-SHA256 under `key` (any length; the protocol's keys are 32 bytes).
    pub fn new(key: &[u8]) -> MacKey {
        // HMAC takes a key of any length: the error is unreachable.
        MacKey(<Hmac<Sha256> as Mac>::new_from_slice(key).unwrap_or_else(|_| unreachable!()))
    }

    /// The full 32-byte HMAC-SHA256 of the concatenation of `parts`.
    pub fn full(&self, parts: &[&[u8]]) -> [u8; 32] {
        let mut m = self.0.clone();
        for p in parts {
            m.update(p);
        }
        m.finalize().into_bytes().into()
    }

    /// The tag of `data`: HMAC-SHA256 truncated to [`TAG_LEN`] bytes.
    pub fn tag(&self, data: &[u8]) -> [u8; TAG_LEN] {
        let full = self.full(&[data]);
        let mut t = [0u8; TAG_LEN];
        t.copy_from_slice(&full[..TAG_LEN]);
        t
    }

    /// Whether `tag` is the tag of `data` (constant-time comparison).
    pub fn verify(&self, data: &[u8], tag: &[u8]) -> bool {
        if tag.len() != TAG_LEN {
            return false;
        }
        let mut m = self.0.clone();
        m.update(data);
        m.verify_truncated_left(tag).is_ok()
    }
}

/// One session's keys, derived from the long-term key and both nonces.
#[derive(Clone, Debug)]
pub struct SessionKeys {
    /// The controller's nonce.
    pub nonce_c: Nonce,
    /// The robot's nonce.
    pub nonce_r: Nonce,
    /// Tags what the robot sends (`K_robot`).
    pub robot: MacKey,
    /// Tags what the controller sends (`K_controller`).
    pub controller: MacKey,
}

impl SessionKeys {
    /// `K_robot`, `K_controller` of the module docs.
    pub fn derive(key: &Key, nonce_c: &Nonce, nonce_r: &Nonce) -> SessionKeys {
        let k = key.mac();
        let dir = |d: u8| MacKey::new(&k.full(&[SESSION_LABEL, &[d], nonce_c, nonce_r]));
        SessionKeys {
            nonce_c: *nonce_c,
            nonce_r: *nonce_r,
            robot: dir(1),
            controller: dir(2),
        }
    }

    /// Whether these are the keys of the nonces `(c, r)`.
    pub fn is(&self, c: &Nonce, r: &Nonce) -> bool {
        &self.nonce_c == c && &self.nonce_r == r
    }
}

/// Source addresses a report keeps (the first ones).
pub const MAX_SOURCES: usize = 8;

/// What an end saw of the authentication: the mode, and the first source addresses of the
/// datagrams it rejected for their tag, their absence or a replay (the counts by reason are
/// in the end's `inbound.rejects`). Allocated once; noting an address allocates nothing.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct AuthReport {
    /// `hmac-sha256-128` with a key, `none` without.
    pub mac: &'static str,
    /// The first [`MAX_SOURCES`] distinct source addresses of rejected datagrams.
    pub sources: Vec<std::net::SocketAddr>,
    /// Rejected datagrams from addresses beyond those.
    pub from_other_sources: u64,
}

impl AuthReport {
    /// The report of an end with or without a key.
    pub fn new(keyed: bool) -> AuthReport {
        AuthReport {
            mac: if keyed { "hmac-sha256-128" } else { "none" },
            sources: Vec::with_capacity(MAX_SOURCES),
            from_other_sources: 0,
        }
    }

    /// Notes the source of a rejected datagram.
    pub fn note(&mut self, from: std::net::SocketAddr) {
        if self.sources.contains(&from) {
            return;
        }
        if self.sources.len() < MAX_SOURCES {
            self.sources.push(from);
        } else {
            self.from_other_sources += 1;
        }
    }

    /// The sources as one line (`none` if empty).
    pub fn sources_line(&self) -> String {
        if self.sources.is_empty() {
            return "none".into();
        }
        let mut s = self
            .sources
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ");
        if self.from_other_sources > 0 {
            s.push_str(&format!(
                " and {} datagram(s) from other addresses",
                self.from_other_sources
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(s: &str) -> Vec<u8> {
        (0..s.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
            .collect()
    }

    /// RFC 4231, test cases 1, 2 and 5 (case 5: the tag truncated to 128 bits).
    #[test]
    fn rfc_4231_vectors() {
        let k = MacKey::new(&[0x0b; 20]);
        assert_eq!(
            k.full(&[b"Hi There"]).to_vec(),
            hex("b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7")
        );
        let k = MacKey::new(b"Jefe");
        assert_eq!(
            k.full(&[b"what do ya want ", b"for nothing?"]).to_vec(),
            hex("5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843")
        );
        let k = MacKey::new(&[0x0c; 20]);
        let t = k.tag(b"Test With Truncation");
        assert_eq!(t.to_vec(), hex("a3b6167473100ee06e0c796c2955552b"));
        assert!(k.verify(b"Test With Truncation", &t));
        let mut bad = t;
        bad[15] ^= 1;
        assert!(!k.verify(b"Test With Truncation", &bad));
        assert!(!k.verify(b"Test With Truncation", &t[..15]));
    }

    #[test]
    fn session_keys_depend_on_both_nonces_and_the_direction() {
        let key = Key::from_bytes([7; KEY_LEN]);
        let (a, b) = ([1; NONCE_LEN], [2; NONCE_LEN]);
        let s = SessionKeys::derive(&key, &a, &b);
        let m = b"a datagram";
        let t = s.robot.tag(m);
        assert!(s.robot.verify(m, &t));
        assert!(!s.controller.verify(m, &t));
        assert!(!SessionKeys::derive(&key, &b, &a).robot.verify(m, &t));
        assert!(!SessionKeys::derive(&key, &a, &a).robot.verify(m, &t));
        let other = Key::from_bytes([8; KEY_LEN]);
        assert!(!SessionKeys::derive(&other, &a, &b).robot.verify(m, &t));
        // The derivation as documented, computed a second way.
        let direct = MacKey::new(&key.mac().full(&[b"ppc-wire-v3 session\x01", &a, &b]));
        assert_eq!(direct.tag(m), t);
        assert_eq!(format!("{key:?} {:?}", s.robot), "Key(..) MacKey(..)");
    }

    #[test]
    fn key_files_are_private_exact_and_never_overwritten() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("k");
        let k = Key::write_new(&p).unwrap();
        assert_eq!(
            std::fs::metadata(&p).unwrap().permissions().mode() & 0o777,
            0o600
        );
        assert_eq!(Key::read_file(&p).unwrap(), k);
        assert!(matches!(
            Key::write_new(&p),
            Err(KeyFileError::Exists { .. })
        ));
        assert_eq!(Key::read_file(&p).unwrap(), k, "untouched");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).unwrap();
        let e = Key::read_file(&p).unwrap_err();
        assert!(e.to_string().contains("mode 0640"), "{e}");
        assert!(e.to_string().contains("chmod 600"), "{e}");
        let short = dir.path().join("short");
        std::fs::write(&short, [1u8; 31]).unwrap();
        std::fs::set_permissions(&short, std::fs::Permissions::from_mode(0o600)).unwrap();
        let e = Key::read_file(&short).unwrap_err();
        assert!(e.to_string().contains("holds 31 bytes"), "{e}");
        let e = Key::read_file(&dir.path().join("missing")).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
        assert_ne!(Key::generate().unwrap(), Key::generate().unwrap());
        assert_ne!(fresh_nonce().unwrap(), [0; NONCE_LEN]);
    }
}
