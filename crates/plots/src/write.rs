//! Font registration and the atomic two-file write.

use std::ffi::OsString;
use std::fs;
use std::io::{Read, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::PlotError;
use crate::render::{FONT_FAMILY, Scene, Target, draw_scene, validate};

/// DejaVu Sans (Bitstream Vera license, see `assets/DejaVuSans-LICENSE.txt`).
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The first 8 bytes of every PNG file.
pub(crate) const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];

/// Register the embedded font with plotters exactly once per process.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// `dir/name + suffix`, appending rather than replacing an extension
/// (`run.v2` becomes `run.v2.svg`).
fn sibling(dir: &Path, name: &OsString, suffix: &str) -> PathBuf {
    let mut n = name.clone();
    n.push(suffix);
    dir.join(n)
}

/// Run a drawing closure, turning a plotters panic into an error.
fn guarded(path: &Path, f: impl FnOnce() -> Result<(), PlotError>) -> Result<(), PlotError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let message = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "non-string panic payload".into());
            Err(PlotError::BackendPanic {
                path: path.to_path_buf(),
                message,
            })
        }
    }
}

/// Removes the temporary files unless disarmed.
struct Cleanup(Vec<PathBuf>);

impl Drop for Cleanup {
    fn drop(&mut self) {
        for p in &self.0 {
            let _ = fs::remove_file(p);
        }
    }
}

fn io_err(op: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> PlotError {
    let path = path.to_path_buf();
    move |source| PlotError::Io { op, path, source }
}

/// Render `scene` to `<stem>.svg` and `<stem>.png`.
///
/// Both are drawn into temporary files in the target directory
/// (`.<name>.svg.tmp.<pid>.<n>` and `.<name>.png.tmp.<pid>.<n>.png`; the PNG
/// one ends in `.png` because plotters' encoder picks the format from the
/// extension), synced, then renamed over the final names. Any error removes
/// the temporaries.
pub(crate) fn write_scene(scene: &Scene<'_>, out_stem: &Path) -> Result<[PathBuf; 2], PlotError> {
    validate(scene)?;
    ensure_font()?;
    let name = out_stem
        .file_name()
        .filter(|n| !n.is_empty())
        .ok_or_else(|| {
            PlotError::invalid(
                "output stem",
                format!("{} has no file name", out_stem.display()),
            )
        })?
        .to_os_string();
    let dir = match out_stem.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    match fs::metadata(&dir) {
        Ok(md) if md.is_dir() => {}
        Ok(_) => {
            return Err(PlotError::OutputDir {
                path: dir,
                source: std::io::Error::new(std::io::ErrorKind::NotADirectory, "not a directory"),
            });
        }
        Err(source) => return Err(PlotError::OutputDir { path: dir, source }),
    }

    let svg_path = sibling(&dir, &name, ".svg");
    let png_path = sibling(&dir, &name, ".png");
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let tag = format!(
        ".tmp.{}.{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    );
    let hidden = {
        let mut h = OsString::from(".");
        h.push(&name);
        h
    };
    let svg_tmp = sibling(&dir, &hidden, &format!(".svg{tag}"));
    let png_tmp = sibling(&dir, &hidden, &format!(".png{tag}.png"));
    let mut cleanup = Cleanup(vec![svg_tmp.clone(), png_tmp.clone()]);

    // SVG: fully in memory first, so drawing errors surface before any file exists.
    let mut svg = String::new();
    guarded(&svg_path, || {
        let root = SVGBackend::with_string(&mut svg, scene.size).into_drawing_area();
        draw_scene(scene, &root, Target::Svg, &svg_path)?;
        root.present().map_err(|e| PlotError::Draw {
            what: "SVG document".into(),
            path: svg_path.clone(),
            message: e.to_string(),
        })
    })?;

    // PNG: plotters' bitmap backend and its image encoder write the temp file.
    guarded(&png_path, || {
        let root = BitMapBackend::new(&png_tmp, scene.size).into_drawing_area();
        draw_scene(scene, &root, Target::Png, &png_path)?;
        root.present().map_err(|e| PlotError::Draw {
            what: "PNG encoding".into(),
            path: png_path.clone(),
            message: e.to_string(),
        })
    })?;
    let mut head = [0_u8; 8];
    let mut f = fs::File::open(&png_tmp).map_err(io_err("open", &png_tmp))?;
    f.read_exact(&mut head).map_err(io_err("read", &png_tmp))?;
    if head != PNG_SIGNATURE {
        return Err(PlotError::Draw {
            what: "PNG encoding".into(),
            path: png_path,
            message: "the encoder did not write a PNG signature".into(),
        });
    }
    f.sync_all().map_err(io_err("sync", &png_tmp))?;
    drop(f);

    let mut out = fs::File::create(&svg_tmp).map_err(io_err("create", &svg_tmp))?;
    out.write_all(svg.as_bytes())
        .map_err(io_err("write", &svg_tmp))?;
    out.sync_all().map_err(io_err("sync", &svg_tmp))?;
    drop(out);

    fs::rename(&svg_tmp, &svg_path).map_err(io_err("rename into place", &svg_path))?;
    fs::rename(&png_tmp, &png_path).map_err(io_err("rename into place", &png_path))?;
    cleanup.0.clear();
    Ok([svg_path, png_path])
}
