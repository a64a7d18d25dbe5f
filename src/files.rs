//! Files written whole or not at all: each goes to `NAME.partial` beside its final name and is
//! renamed into place when complete, so an interrupted or failed write never leaves a torn file
//! under the final name.

use std::path::{Path, PathBuf};

/// `NAME.partial` beside `path`.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// The file that writing `path` through its partial file makes: `path` itself, or the file a
/// symbolic link there points to (the link stays a link). Refused, with the reason, where `path`
/// is something other than a file (a device such as /dev/null, a pipe, a folder): the rename
/// would put a file in its place.
pub fn write_target(path: &Path) -> std::io::Result<PathBuf> {
    let Ok(meta) = std::fs::symlink_metadata(path) else {
        return Ok(path.to_path_buf());
    };
    let target = if meta.file_type().is_symlink() {
        match std::fs::canonicalize(path) {
            Ok(t) => t,
            // A link to a file yet to be made: that file.
            Err(_) => {
                let to = std::fs::read_link(path)?;
                match path.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                }
            }
        }
    } else {
        path.to_path_buf()
    };
    match std::fs::metadata(&target) {
        Ok(m) if !m.is_file() => Err(std::io::Error::other(
            "not a regular file (a device, a pipe or a folder): it is left as it is",
        )),
        _ => Ok(target),
    }
}

/// Writes `bytes` as `path` through its partial file.
pub fn write_whole(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let path = write_target(path)?;
    let tmp = partial_path(&path);
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, &path)
}

/// A buffered file that keeps its first error: writers that write on drop (the GIF encoder's
/// trailer) or log and drop write errors (the `foxglove` MCAP writer) would otherwise lose them.
/// Read it back with [`CheckedFile::error`]; [`CheckedFile::into_file`] flushes and gives the file.
pub struct CheckedFile {
    out: Option<std::io::BufWriter<std::fs::File>>,
    error: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

impl CheckedFile {
    /// Writes to `file` through a buffer.
    pub fn new(file: std::fs::File) -> Self {
        Self {
            out: Some(std::io::BufWriter::new(file)),
            error: Default::default(),
        }
    }

    /// The first error met so far, if any (shared: it can be read after the writer is gone).
    pub fn error(&self) -> std::sync::Arc<std::sync::Mutex<Option<String>>> {
        self.error.clone()
    }

    fn keep<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r
            && let Ok(mut slot) = self.error.lock()
        {
            slot.get_or_insert_with(|| e.to_string());
        }
        r
    }

    fn out(&mut self) -> std::io::Result<&mut std::io::BufWriter<std::fs::File>> {
        self.out
            .as_mut()
            .ok_or_else(|| std::io::Error::other("the file was already taken"))
    }

    /// Flushes and returns the file.
    pub fn into_file(mut self) -> std::io::Result<std::fs::File> {
        let out = self.out()?;
        let r = std::io::Write::flush(out);
        self.keep(r)?;
        match self.out.take() {
            Some(out) => out.into_inner().map_err(|e| e.into_error()),
            None => Err(std::io::Error::other("the file was already taken")),
        }
    }
}

impl std::io::Write for CheckedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.out().and_then(|o| o.write(buf));
        self.keep(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.out().and_then(|o| o.flush());
        self.keep(r)
    }
}

impl std::io::Seek for CheckedFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        let r = self.out().and_then(|o| o.seek(pos));
        self.keep(r)
    }
}

impl Drop for CheckedFile {
    fn drop(&mut self) {
        if let Some(out) = self.out.as_mut() {
            let r = std::io::Write::flush(out);
            let _ = self.keep(r);
        }
    }
}

/// `img` encoded as PNG.
pub fn png_bytes<P, C>(img: &image::ImageBuffer<P, C>) -> image::ImageResult<Vec<u8>>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )?;
    Ok(bytes)
}
