use std::io::Write;
use std::path::Path;

use super::Image;

/// The image as PNG bytes, with fixed encoder settings (so that the same
/// image always gives the same bytes).
pub fn encode_png(image: &Image, srgb: bool) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, image.width, image.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Default);
        enc.set_filter(png::FilterType::Paeth);
        enc.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
        if srgb {
            enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        }
        let mut w = enc.write_header()?;
        w.write_image_data(&image.to_rgb8(srgb))?;
    }
    Ok(out)
}

/// Writes the image to `path` as PNG.
pub fn write_png(image: &Image, srgb: bool, path: &Path) -> std::io::Result<()> {
    let bytes = encode_png(image, srgb).map_err(std::io::Error::other)?;
    let mut f = std::fs::File::create(path)?;
    f.write_all(&bytes)
}
