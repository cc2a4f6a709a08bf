//! Reading a file: the GLB header, the document (versions, required extensions, accessor
//! indices, then gltf-json's validation), the buffers and the images, through the URI sandbox.

use std::path::Path;

use super::{placeholder_image, unsupported_required, Importer, SUPPORTED_EXTENSIONS};
use crate::error::Result;
use crate::scene::{ImageData, Scene};

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let mut acc = 0u32;
    let mut bits = 0;
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return None,
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let hex = std::str::from_utf8(&b[i + 1..i + 3]).ok();
            if let Some(v) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

impl Importer<'_> {
    /// Reads an external or data URI, at most `limit` bytes (a buffer's declared length).
    ///
    /// The sandbox: only `data:` URIs and relative paths; the percent-decoded path is normalised
    /// (`.` and `..` removed), must stay inside the glTF file's folder, and after symlinks are
    /// resolved must still lie inside it (unless [`ImportOptions::allow_outside`]); only regular
    /// files are opened, no larger than [`ImportOptions::max_file_bytes`]. Errors name the URI
    /// and the rule it broke, never the file's contents.
    fn read_uri(&self, what: &str, uri: &str, limit: Option<usize>) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (_, data) = rest
                .split_once(";base64,")
                .ok_or_else(|| self.err(format!("{what}: only base64 data URIs are supported")))?;
            if data.len() as u64 / 4 * 3 > self.options.max_file_bytes {
                return Err(self.err(format!("{what}: data URI larger than the import limit")));
            }
            return base64_decode(data).ok_or_else(|| self.err(format!("{what}: invalid base64 data")));
        }
        // A scheme is letters, digits, `+`, `-` or `.` before the first `:` (RFC 3986 §3.1).
        if let Some((scheme, _)) = uri.split_once(':') {
            if !scheme.is_empty()
                && scheme
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
            {
                return Err(self.err(format!(
                    "{what}: URI scheme `{scheme}:` is not supported (only relative paths and data: URIs)"
                )));
            }
        }
        let base = self
            .base
            .ok_or_else(|| self.err(format!("{what}: external file `{uri}` but no base folder")))?;
        let decoded = percent_decode(uri);
        let relative = Path::new(&decoded);
        let outside = |why: &str| {
            self.err(format!(
                "{what}: `{uri}` {why}; external files must lie inside the glTF file's folder \
                 (--allow-outside-assets for trusted files)"
            ))
        };
        let mut normal = std::path::PathBuf::new();
        for c in relative.components() {
            use std::path::Component;
            match c {
                Component::Normal(p) => normal.push(p),
                Component::CurDir => {}
                Component::ParentDir => {
                    if !normal.pop() && !self.options.allow_outside {
                        return Err(outside("leaves the folder through `..`"));
                    }
                    if self.options.allow_outside && normal.as_os_str().is_empty() {
                        normal.push("..");
                    }
                }
                Component::RootDir | Component::Prefix(_) => {
                    if !self.options.allow_outside {
                        return Err(outside("is an absolute path"));
                    }
                    normal = relative.to_path_buf();
                    break;
                }
            }
        }
        let path = base.join(&normal);
        let io = |e: std::io::Error| self.err(format!("{what} (`{uri}`): {e}"));
        let real = std::fs::canonicalize(&path).map_err(io)?;
        if !self.options.allow_outside {
            let root = std::fs::canonicalize(if base.as_os_str().is_empty() {
                Path::new(".")
            } else {
                base
            })
            .map_err(io)?;
            if !real.starts_with(&root) {
                return Err(outside("resolves (through a link) outside the folder"));
            }
        }
        let meta = std::fs::metadata(&real).map_err(io)?;
        if !meta.is_file() {
            return Err(self.err(format!("{what} (`{uri}`): not a regular file")));
        }
        if meta.len() > self.options.max_file_bytes {
            return Err(self.err(format!(
                "{what} (`{uri}`): {} bytes, over the import limit of {} bytes",
                meta.len(),
                self.options.max_file_bytes
            )));
        }
        use std::io::Read as _;
        let file = std::fs::File::open(&real).map_err(io)?;
        let cap = limit.map_or(meta.len(), |l| (l as u64).min(meta.len()));
        let mut data = Vec::with_capacity(cap as usize);
        file.take(cap).read_to_end(&mut data).map_err(io)?;
        Ok(data)
    }

    /// A GLB file's 12-byte header (magic `glTF`, version, total length), checked before the
    /// parser subtracts the header size from the length: a length below 12 or beyond the data
    /// is refused here (found by fuzzing: the subtraction underflowed).
    fn check_glb_header(&self, bytes: &[u8]) -> Result<()> {
        if !bytes.starts_with(b"glTF") {
            return Ok(());
        }
        let word = |i: usize| {
            bytes
                .get(i..i + 4)
                .map(|w| u32::from_le_bytes([w[0], w[1], w[2], w[3]]))
        };
        let (Some(version), Some(length)) = (word(4), word(8)) else {
            return Err(self.err(format!("GLB header: {} bytes, the header needs 12", bytes.len())));
        };
        if version != 2 {
            return Err(self.err(format!("GLB version {version}: this importer reads GLB 2")));
        }
        if length < 12 || length as usize > bytes.len() {
            return Err(self.err(format!(
                "GLB header: total length {length} is not within the header size (12) and the data ({} bytes)",
                bytes.len()
            )));
        }
        Ok(())
    }

    /// The document, checked: the GLB header, `asset.version` and `minVersion`, the required
    /// extensions, every primitive's accessor indices (which gltf-json indexes unchecked), then
    /// gltf-json's own validation.
    pub(super) fn parse(&self, bytes: &[u8]) -> Result<gltf::Gltf> {
        self.check_glb_header(bytes)?;
        // Parse, check what gltf-json's validation indexes without bounds checks (it panics on a
        // POSITION accessor index out of range), then validate.
        let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| self.err(format!("{e}")))?;
        let mut json = raw.document.into_json();
        // asset.version is "<major>.<minor>"; this importer reads major version 2, and a file
        // whose minVersion is above 2.0 needs features it does not know.
        let major = |v: &str| v.split('.').next().and_then(|m| m.parse::<u32>().ok());
        if major(&json.asset.version) != Some(2) {
            return Err(self.err(format!(
                "asset version `{}`: this importer reads glTF 2.x",
                json.asset.version
            )));
        }
        if let Some(min) = &json.asset.min_version {
            if min.as_str() != "2.0" {
                return Err(self.err(format!(
                    "asset minVersion `{min}`: this importer implements glTF 2.0"
                )));
            }
        }
        // Before gltf-json's validation, which reports an unknown required extension as invalid
        // glTF: the engine names what it does not implement.
        for ext in &json.extensions_required {
            if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
                return Err(self.err(unsupported_required(ext)));
            }
        }
        // The supported ones the engine reads itself (from the raw extension values) are
        // unknown to gltf-json, whose validation would refuse them as required: checked here.
        json.extensions_required
            .retain(|e| gltf::json::extensions::ENABLED_EXTENSIONS.contains(&e.as_str()));
        for (m, mesh) in json.meshes.iter().enumerate() {
            for (p, prim) in mesh.primitives.iter().enumerate() {
                let bad = prim
                    .attributes
                    .values()
                    .chain(prim.indices.iter())
                    .map(|a| a.value())
                    .find(|&a| a >= json.accessors.len());
                if let Some(a) = bad {
                    return Err(self.err(format!(
                        "mesh {m} primitive {p}: accessor {a} out of range ({} accessors)",
                        json.accessors.len()
                    )));
                }
            }
        }
        let document = gltf::Document::from_json(json).map_err(|e| self.err(format!("{e}")))?;
        let gltf = gltf::Gltf {
            document,
            blob: raw.blob,
        };
        Ok(gltf)
    }

    /// The buffers' bytes (the GLB chunk or a URI each), at least their declared lengths, and
    /// every buffer view inside its buffer.
    pub(super) fn buffers(&self, doc: &gltf::Document, mut blob: Option<Vec<u8>>) -> Result<Vec<Vec<u8>>> {
        let mut buffers: Vec<Vec<u8>> = Vec::new();
        for b in doc.buffers() {
            let what = format!("buffer {}", b.index());
            let data = match b.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                    self.err(format!(
                        "{what}: refers to the GLB binary chunk, which is missing"
                    ))
                })?,
                gltf::buffer::Source::Uri(uri) => self.read_uri(&what, uri, Some(b.length()))?,
            };
            if data.len() < b.length() {
                return Err(self.err(format!("{what}: {} bytes, {} declared", data.len(), b.length())));
            }
            buffers.push(data);
        }
        for v in doc.views() {
            let len = buffers.get(v.buffer().index()).map(Vec::len).unwrap_or(0);
            if v.offset().checked_add(v.length()).is_none_or(|end| end > len) {
                return Err(self.err(format!(
                    "buffer view {}: bytes {}..{} outside buffer {} ({len} bytes)",
                    v.index(),
                    v.offset(),
                    v.offset().saturating_add(v.length()),
                    v.buffer().index()
                )));
            }
        }
        Ok(buffers)
    }

    /// The images, decoded to RGBA8 into `scene.images` (in the file's order; with
    /// [`super::ImportOptions::placeholder_textures`] one that cannot be read is a checker, with a
    /// warning).
    pub(super) fn images(
        &mut self,
        doc: &gltf::Document,
        buffers: &[Vec<u8>],
        scene: &mut Scene,
    ) -> Result<()> {
        for img in doc.images() {
            let what = format!("image {}", img.index());
            let (data, label) = match img.source() {
                gltf::image::Source::View { view, .. } => {
                    let b = &buffers[view.buffer().index()];
                    (
                        b[view.offset()..view.offset() + view.length()].to_vec(),
                        what.clone(),
                    )
                }
                gltf::image::Source::Uri { uri, .. } => {
                    let label = if uri.starts_with("data:") {
                        what.clone()
                    } else {
                        format!("{what} (`{uri}`)")
                    };
                    match self.read_uri(&what, uri, None) {
                        Ok(data) => (data, label),
                        Err(e) if self.options.placeholder_textures => {
                            self.warn(format!("{e}; drawn with a checker placeholder"));
                            scene.images.push(placeholder_image(&label));
                            continue;
                        }
                        Err(e) => return Err(e),
                    }
                }
            };
            let decoded = match image::load_from_memory(&data) {
                Ok(d) => d,
                Err(e) if self.options.placeholder_textures => {
                    self.warn(format!("{label}: {e}; drawn with a checker placeholder"));
                    scene.images.push(placeholder_image(&label));
                    continue;
                }
                Err(e) => return Err(self.err(format!("{label}: {e}"))),
            };
            let name = img.name().map(str::to_string).unwrap_or(label);
            scene.images.push(ImageData::from_dynamic(&name, decoded));
        }
        Ok(())
    }
}
