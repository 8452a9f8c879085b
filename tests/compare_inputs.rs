//! `raylit compare` on bad and unusual input: channels missing from either image, NaN
//! against numbers, NaN and infinity in both; and the library's comparison of films without
//! layers.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use exr::prelude::*;
use glam::Vec3;
use raylit::compare::{compare, missing_channels};
use raylit::film::Film;

/// Width and height of the synthetic images.
const W: usize = 3;
const H: usize = 2;
/// The synthetic images' one miss (depth `+inf`); the reference covers the other pixels.
const MISS: usize = 4;

/// The channels raylit writes, grouped as `raylit compare` reports them (`Z` with RGBA).
const LAYERS: [(&str, &[&str]); 6] = [
    ("RGBA", &["R", "G", "B", "A", "Z"]),
    ("N", &["N.X", "N.Y", "N.Z"]),
    ("emission", &["emission.R", "emission.G", "emission.B"]),
    ("ambient", &["ambient.R", "ambient.G", "ambient.B"]),
    ("diffuse", &["diffuse.R", "diffuse.G", "diffuse.B"]),
    ("specular", &["specular.R", "specular.G", "specular.B"]),
];

/// An image as channel name and values, row by row.
type Channels = Vec<(String, Vec<f32>)>;

/// Every channel raylit writes, each with its own values; depth `+inf` at `MISS` and
/// smooth elsewhere (so that `RGBA-in` has pixels).
fn full() -> Channels {
    let names = LAYERS.iter().flat_map(|(_, c)| c.iter());
    names
        .enumerate()
        .map(|(k, &name)| {
            let values = (0..W * H)
                .map(|i| match name {
                    "Z" if i == MISS => f32::INFINITY,
                    "Z" => 2.0 + 0.001 * i as f32,
                    _ => 0.05 * k as f32 + 0.01 * i as f32,
                })
                .collect();
            (name.to_string(), values)
        })
        .collect()
}

/// How many pixels of the synthetic images are hits with no miss beside them.
fn interior() -> usize {
    let beside_miss = |i: usize| {
        let (x, y, mx, my) = (i % W, i / W, MISS % W, MISS / W);
        x.abs_diff(mx) + y.abs_diff(my) <= 1
    };
    (0..W * H).filter(|&i| !beside_miss(i)).count()
}

/// `image` without the channels `drop`.
fn without(mut image: Channels, drop: &[&str]) -> Channels {
    image.retain(|(name, _)| !drop.contains(&name.as_str()));
    image
}

/// Sets channel `name` of pixel `i` to `value`.
fn set(image: &mut Channels, name: &str, i: usize, value: f32) {
    let (_, values) = image.iter_mut().find(|(n, _)| n == name).expect(name);
    values[i] = value;
}

/// Writes `image` as a one-part f32 EXR `dir/name`.
fn write(dir: &Path, name: &str, image: &Channels) -> PathBuf {
    let channels: Vec<AnyChannel<FlatSamples>> = image
        .iter()
        .map(|(n, v)| AnyChannel::new(n.as_str(), FlatSamples::F32(v.clone())))
        .collect();
    let layer = Layer::new(
        (W, H),
        LayerAttributes::default(),
        Encoding::UNCOMPRESSED,
        AnyChannels::sort(channels.into()),
    );
    let path = dir.join(name);
    Image::from_layer(layer).write().to_file(&path).unwrap();
    path
}

fn raylit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_raylit"))
}

fn run_compare(test: &Path, reference: &Path) -> Output {
    raylit()
        .arg("compare")
        .arg(test)
        .arg(reference)
        .output()
        .expect("could not start raylit")
}

/// One row of the report.
#[derive(Debug)]
struct Row {
    max_abs: f64,
    rmse: f64,
    psnr: f64,
    pixels: usize,
    nan: usize,
}

/// The report of a successful `raylit compare`: its rows by layer, and the pixels whose
/// coverage differs.
fn report(out: &Output) -> (Vec<(String, Row)>, usize) {
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "raylit compare failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let mut lines = stdout.lines();
    let head: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    assert_eq!(
        head,
        ["layer", "max_abs", "rmse", "psnr", "pixels", "nan", "worst", "at"]
    );
    let mut rows = Vec::new();
    let mut coverage = None;
    for line in lines {
        if let Some(n) = line.strip_prefix("coverage differs at ") {
            coverage = Some(n.trim_end_matches(" pixels").parse().unwrap());
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let row = Row {
            max_abs: f[1].parse().unwrap(),
            rmse: f[2].parse().unwrap(),
            psnr: f[3].parse().unwrap(),
            pixels: f[4].parse().unwrap(),
            nan: f[5].parse().unwrap(),
        };
        rows.push((f[0].to_string(), row));
    }
    (rows, coverage.expect("the coverage line"))
}

fn row<'a>(rows: &'a [(String, Row)], layer: &str) -> &'a Row {
    &rows
        .iter()
        .find(|(l, _)| l == layer)
        .unwrap_or_else(|| panic!("no {layer} row in {rows:?}"))
        .1
}

/// The error message of a failed run, after checking that it failed cleanly.
fn failure(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "raylit compare succeeded");
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.stdout.is_empty(), "a report was printed");
    stderr
}

/// An image with only `R` is refused, whichever side it is on, naming the file and the
/// four channels it lacks of those every comparison needs.
#[test]
fn only_red_is_refused_as_test_or_reference() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.exr", &full());
    let only_r: Channels = full().into_iter().filter(|(n, _)| n == "R").collect();
    let red = write(dir.path(), "red.exr", &only_r);
    for out in [run_compare(&good, &red), run_compare(&red, &good)] {
        let stderr = failure(&out);
        assert!(stderr.contains(&red.display().to_string()), "{stderr}");
        assert!(stderr.contains("missing channels G B A Z"), "{stderr}");
        assert!(!stderr.contains(&good.display().to_string()), "{stderr}");
    }
}

/// A component layer (all three channels) in one image only is refused, naming the image
/// without it and its channels; in neither image, it is left out of the report.
#[test]
fn a_layer_in_one_image_only_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.exr", &full());
    let specular = LAYERS[5].1;
    let lacking = write(dir.path(), "lacking.exr", &without(full(), specular));
    let want = format!(
        "{}: missing channels {}",
        lacking.display(),
        specular.join(" ")
    );
    for out in [run_compare(&lacking, &good), run_compare(&good, &lacking)] {
        let stderr = failure(&out);
        assert!(stderr.contains(&want), "{stderr}");
    }
    let (rows, _) = report(&run_compare(&lacking, &lacking));
    let layers: Vec<&str> = rows.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(
        layers,
        ["RGBA", "RGBA-in", "Z", "N", "emission", "ambient", "diffuse"]
    );
}

/// Part of a layer is refused even when both images lack the same part: the normal with
/// only `N.X`.
#[test]
fn part_of_a_layer_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let part = write(dir.path(), "part.exr", &without(full(), &["N.Y", "N.Z"]));
    let good = write(dir.path(), "good.exr", &full());
    for out in [
        run_compare(&part, &good),
        run_compare(&good, &part),
        run_compare(&part, &part),
    ] {
        let stderr = failure(&out);
        assert!(
            stderr.contains(&format!("{}: missing channels N.Y N.Z", part.display())),
            "{stderr}"
        );
    }
}

/// Identical images, with a NaN and infinities at the same samples in both, measure 0 in
/// every layer (`RGBA-in` over the hits with no miss beside them); a known difference is
/// measured exactly.
#[test]
fn identical_images_measure_zero_and_a_difference_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let mut image = full();
    set(&mut image, "G", 1, f32::NAN);
    set(&mut image, "B", 2, f32::INFINITY);
    set(&mut image, "N.X", 3, f32::NEG_INFINITY);
    let a = write(dir.path(), "a.exr", &image);
    let b = write(dir.path(), "b.exr", &image);
    let (rows, coverage) = report(&run_compare(&a, &b));
    assert_eq!(rows.len(), 8);
    assert_eq!(coverage, 0);
    let covered = W * H - 1;
    for (layer, r) in &rows {
        assert_eq!(r.max_abs, 0.0, "{layer}");
        assert_eq!(r.rmse, 0.0, "{layer}");
        assert_eq!(r.psnr, f64::INFINITY, "{layer}");
        assert_eq!(r.nan, 0, "{layer}");
        let pixels = if layer == "RGBA-in" {
            interior()
        } else {
            covered
        };
        assert_eq!(r.pixels, pixels, "{layer}");
    }

    // 0.25 more diffuse green at one covered pixel: max 0.25 and an RMSE over the 3
    // channels of the 5 covered pixels; a change at the miss is not compared.
    let mut changed = image.clone();
    let green = changed.iter().find(|(n, _)| n == "diffuse.G").unwrap().1[0];
    set(&mut changed, "diffuse.G", 0, green + 0.25);
    set(&mut changed, "diffuse.R", MISS, 7.0);
    let c = write(dir.path(), "c.exr", &changed);
    let (rows, _) = report(&run_compare(&c, &b));
    let d = row(&rows, "diffuse");
    let step = f64::from(green + 0.25) - f64::from(green);
    let mse = step * step / (3 * covered) as f64;
    assert!((d.max_abs - step).abs() < 1e-3 * step, "{d:?}");
    assert!((d.rmse - mse.sqrt()).abs() < 1e-3 * mse.sqrt(), "{d:?}");
    assert!((d.psnr - -10.0 * mse.log10()).abs() < 0.1, "{d:?}");
    for layer in ["RGBA", "Z", "N", "specular"] {
        assert_eq!(row(&rows, layer).max_abs, 0.0, "{layer}");
    }
}

/// A NaN against a number, either way round, is an infinite difference (RMSE too, PSNR
/// `-inf`, never `inf`) and is counted; the other layers are unaffected.
#[test]
fn nan_against_a_number_is_an_infinite_difference() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.exr", &full());
    let mut image = full();
    set(&mut image, "R", 0, f32::NAN);
    set(&mut image, "A", 0, f32::NAN);
    set(&mut image, "ambient.B", 2, f32::NAN);
    let nan = write(dir.path(), "nan.exr", &image);
    for out in [run_compare(&nan, &good), run_compare(&good, &nan)] {
        let (rows, coverage) = report(&out);
        assert_eq!(coverage, 0);
        for (layer, nans) in [("RGBA", 2), ("RGBA-in", 2), ("ambient", 1)] {
            let r = row(&rows, layer);
            assert_eq!(r.max_abs, f64::INFINITY, "{layer}");
            assert_eq!(r.rmse, f64::INFINITY, "{layer}");
            assert_eq!(r.psnr, f64::NEG_INFINITY, "{layer}");
            assert_eq!(r.nan, nans, "{layer}");
        }
        for layer in ["Z", "N", "emission", "diffuse", "specular"] {
            let r = row(&rows, layer);
            assert_eq!((r.max_abs, r.nan), (0.0, 0), "{layer}");
            assert_eq!(r.psnr, f64::INFINITY, "{layer}");
        }
    }
}

/// An image of NaN everywhere, depth too, is compared everywhere as a hit: as the
/// reference every channel of every pixel is a NaN against a number (depth where the test
/// has a hit, its miss counted as a coverage difference); as the test, every channel of
/// the reference's hits.
#[test]
fn an_image_of_nan_is_not_read_as_empty() {
    let dir = tempfile::tempdir().unwrap();
    let good = write(dir.path(), "good.exr", &full());
    let all_nan: Channels = full()
        .into_iter()
        .map(|(n, v)| (n, vec![f32::NAN; v.len()]))
        .collect();
    let nan = write(dir.path(), "nan.exr", &all_nan);
    let hits = W * H - 1;
    for (out, covered, depth) in [
        (run_compare(&good, &nan), W * H, hits),
        (run_compare(&nan, &good), hits, hits),
    ] {
        let (rows, coverage) = report(&out);
        assert_eq!(coverage, W * H - hits);
        for (layer, r) in &rows {
            let (pixels, channels) = match layer.as_str() {
                "RGBA" => (covered, 4),
                "Z" => (depth, 1),
                "RGBA-in" => continue,
                _ => (covered, 3),
            };
            assert_eq!(r.pixels, pixels, "{layer}");
            assert_eq!(r.nan, pixels * channels, "{layer}");
            assert_eq!(r.max_abs, f64::INFINITY, "{layer}");
            assert_eq!(r.psnr, f64::NEG_INFINITY, "{layer}");
        }
    }
}

/// An EXR raylit renders compares with itself as 0 in all eight layers, and against a
/// render with more light as different in RGBA and the components but not in Z or N.
#[test]
fn rendered_images_compare() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/lit.toml");
    let render = |name: &str, set: &[&str]| {
        let path = dir.path().join(name);
        let mut cmd = raylit();
        cmd.arg("render").arg(&scene).arg("-o").arg(&path);
        cmd.args([
            "--width",
            "24",
            "--height",
            "18",
            "--samples",
            "1",
            "--quiet",
        ]);
        for s in set {
            cmd.args(["--set", s]);
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        path
    };
    let a = render("a.exr", &[]);
    let b = render("b.exr", &["shading.ambient=[0.5, 0.5, 0.5]"]);
    let (rows, coverage) = report(&run_compare(&a, &a));
    assert_eq!(coverage, 0);
    let layers: Vec<&str> = rows.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(
        layers,
        ["RGBA", "RGBA-in", "Z", "N", "emission", "ambient", "diffuse", "specular"]
    );
    assert!(row(&rows, "RGBA").pixels > 0);
    for (layer, r) in &rows {
        assert_eq!(
            (r.max_abs, r.psnr, r.nan),
            (0.0, f64::INFINITY, 0),
            "{layer}"
        );
    }
    let (rows, coverage) = report(&run_compare(&b, &a));
    assert_eq!(coverage, 0);
    for layer in ["Z", "N", "diffuse", "specular"] {
        assert_eq!(row(&rows, layer).max_abs, 0.0, "{layer}");
    }
    for layer in ["RGBA", "ambient"] {
        let r = row(&rows, layer);
        assert!(r.max_abs > 0.0 && r.max_abs.is_finite(), "{layer}: {r:?}");
    }
}

/// Films without layers (as `raylit bench` compares) measure RGBA and Z, against each other
/// and against a film with layers, whose layers are left out of the result and named by
/// `missing_channels`.
#[test]
fn films_without_layers_compare_on_rgba_and_depth() {
    let film = |layers: bool, red: f32| {
        let mut f = Film::new(2, 1, layers);
        f.color = vec![[red, 0.5, 0.25, 1.0], [0.0, 0.0, 0.0, 0.0]];
        f.depth = vec![3.0, f32::INFINITY];
        if layers {
            f.normal[0] = Vec3::Z;
        }
        f
    };
    let (bare, layered) = (film(false, 0.75), film(true, 0.5));
    for (test, reference, red) in [
        (&bare, &film(false, 0.5), 0.25),
        (&bare, &layered, 0.25),
        (&layered, &bare, 0.25),
    ] {
        let (layers, coverage) = compare(test, reference);
        assert_eq!(coverage, 0);
        let names: Vec<&str> = layers.iter().map(|l| l.layer).collect();
        assert_eq!(names, ["RGBA", "RGBA-in", "Z"]);
        assert_eq!((layers[0].max_abs, layers[0].pixels), (red, 1));
        assert_eq!((layers[2].max_abs, layers[2].pixels), (0.0, 1));
    }
    let want: Vec<&str> = LAYERS[1..]
        .iter()
        .flat_map(|(_, c)| c.iter().copied())
        .collect();
    assert_eq!(missing_channels(&bare, &layered), want);
    assert!(missing_channels(&layered, &bare).is_empty());
    assert!(missing_channels(&bare, &bare).is_empty());
}
