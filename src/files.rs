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
