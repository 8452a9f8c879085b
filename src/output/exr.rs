//! EXR: linear f32, one part, channels named `layer.channel` as Blender and Nuke write them.

use exr::prelude::*;

use crate::film::Film;

/// Channel names of the component layers, in film order.
const COMPONENTS: [&str; 4] = ["emission", "ambient", "diffuse", "specular"];

pub(super) fn encode(film: &Film) -> std::result::Result<Vec<u8>, String> {
    let mut channels: Vec<AnyChannel<FlatSamples>> = Vec::new();
    let mut add = |name: String, values: Vec<f32>| {
        channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(values)));
    };
    for (k, name) in ["R", "G", "B", "A"].into_iter().enumerate() {
        add(name.into(), film.color.iter().map(|c| c[k]).collect());
    }
    add("Z".into(), film.depth.clone());
    let n = film.depth.len();
    for (k, axis) in ["X", "Y", "Z"].into_iter().enumerate() {
        add(
            format!("N.{axis}"),
            (0..n).map(|i| film.normal_at(i)[k]).collect(),
        );
    }
    for (layer, name) in COMPONENTS.into_iter().enumerate() {
        for (k, c) in ["R", "G", "B"].into_iter().enumerate() {
            add(
                format!("{name}.{c}"),
                (0..n).map(|i| film.component_at(layer, i)[k]).collect(),
            );
        }
    }
    encode_channels(film.width, film.height, channels)
}

/// An image of `channels` (row-major from the top, `width * height` samples each).
pub(super) fn encode_channels(
    width: u32,
    height: u32,
    channels: Vec<AnyChannel<FlatSamples>>,
) -> std::result::Result<Vec<u8>, String> {
    let layer = Layer::new(
        (width as usize, height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels.into()),
    );
    let mut bytes = std::io::Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut bytes)
        .map_err(|e| format!("EXR encoding failed: {e}"))?;
    Ok(bytes.into_inner())
}
