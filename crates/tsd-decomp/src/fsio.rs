//! Reading the files tsd is given (maps, images, models, configs): regular files only.
//!
//! A device, a FIFO or a socket given where a file is expected (`/dev/zero`, `/dev/stdin`, a
//! named pipe) is refused before anything is read: `/dev/zero` as a map once read until memory
//! ran out. The workspace's writer is `tsd_sim::fsio::write_atomic`.

use std::io::{Error, ErrorKind, Read};
use std::path::Path;

/// The bytes of the regular file `path` (links followed). A path that exists but is not a
/// regular file is an [`ErrorKind::InvalidInput`] error; a folder keeps its own error.
pub fn read_regular(path: &Path) -> std::io::Result<Vec<u8>> {
    // `stat` first: opening a FIFO would block until a writer came.
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() && !meta.is_dir() {
        return Err(Error::new(
            ErrorKind::InvalidInput,
            "not a regular file (a device, FIFO or socket): refused, not read",
        ));
    }
    let mut file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0).min(1 << 30));
    file.read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// [`read_regular`] as UTF-8 text (invalid UTF-8 is [`ErrorKind::InvalidData`]).
pub fn read_regular_to_string(path: &Path) -> std::io::Result<String> {
    String::from_utf8(read_regular(path)?)
        .map_err(|_| Error::new(ErrorKind::InvalidData, "stream did not contain valid UTF-8"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn a_device_is_refused_and_a_file_is_read() {
        let err = read_regular(Path::new("/dev/zero")).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::InvalidInput, "{err}");
        let dir = std::env::temp_dir().join(format!("tsd-fsio-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.txt");
        std::fs::write(&p, "héllo").unwrap();
        assert_eq!(read_regular_to_string(&p).unwrap(), "héllo");
        std::fs::write(&p, [0xff, 0xfe]).unwrap();
        assert_eq!(
            read_regular_to_string(&p).unwrap_err().kind(),
            ErrorKind::InvalidData
        );
        let fifo = dir.join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.map(|s| s.success()).unwrap_or(false) {
            // Refused at once, not blocked in `open` waiting for a writer.
            let err = read_regular(&fifo).unwrap_err();
            assert_eq!(err.kind(), ErrorKind::InvalidInput, "{err}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
