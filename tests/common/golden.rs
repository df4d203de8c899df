//! Golden images with `-actual` and `-difference` outputs and explicit blessing.

use std::path::{Path, PathBuf};

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Compares `actual` with `tests/golden/<name>.png`. Metric: per-channel 8-bit difference
/// after the tone map; passes when the mean is ≤ 1.0 and at most 0.5 % of channels differ by
/// more than 8. On failure `target/golden/<name>-actual.png` and `-difference.png` are written.
/// Blessing is explicit: `FURPRT_BLESS=1` (tools/bless.sh) overwrites the golden image.
pub fn check(name: &str, actual: &image::RgbImage) {
    let golden = golden_dir().join(format!("{name}.png"));
    if std::env::var_os("FURPRT_BLESS").is_some() {
        actual.save(&golden).unwrap();
        eprintln!("blessed {}", golden.display());
        return;
    }
    let out_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/golden");
    let fail = |why: String, diff: Option<image::RgbImage>| -> ! {
        std::fs::create_dir_all(&out_dir).unwrap();
        actual
            .save(out_dir.join(format!("{name}-actual.png")))
            .unwrap();
        if let Some(d) = diff {
            d.save(out_dir.join(format!("{name}-difference.png")))
                .unwrap();
        }
        panic!(
            "{why}; wrote {}/{name}-actual.png (bless with tools/bless.sh)",
            out_dir.display()
        );
    };
    let Ok(expected) = image::open(&golden) else {
        fail(format!("no golden image at {}", golden.display()), None);
    };
    let expected = expected.to_rgb8();
    if expected.dimensions() != actual.dimensions() {
        fail(
            format!(
                "size {:?} vs golden {:?}",
                actual.dimensions(),
                expected.dimensions()
            ),
            None,
        );
    }
    let (mean, frac, diff) = difference(actual, &expected);
    eprintln!(
        "golden {name}: mean diff {mean:.3}, {:.3} % over 8",
        100.0 * frac
    );
    if !within_tolerance(mean, frac) {
        fail(
            format!(
                "differs from {}: mean {mean:.3}, {:.3} % of channels over 8",
                golden.display(),
                100.0 * frac
            ),
            Some(diff),
        );
    }
}

/// The golden metric of `actual` against `expected` (the same size): the mean per-channel
/// 8-bit difference, the fraction of channels differing by more than 8, and a difference
/// image (×8).
pub fn difference(
    actual: &image::RgbImage,
    expected: &image::RgbImage,
) -> (f64, f64, image::RgbImage) {
    let mut diff = image::RgbImage::new(actual.width(), actual.height());
    let (mut sum, mut big, mut n) = (0u64, 0u64, 0u64);
    for (x, y, p) in actual.enumerate_pixels() {
        let q = expected.get_pixel(x, y);
        let mut dp = [0u8; 3];
        for c in 0..3 {
            let d = (p[c] as i32 - q[c] as i32).unsigned_abs();
            sum += d as u64;
            big += (d > 8) as u64;
            n += 1;
            dp[c] = (d * 8).min(255) as u8;
        }
        diff.put_pixel(x, y, image::Rgb(dp));
    }
    (
        sum as f64 / n.max(1) as f64,
        big as f64 / n.max(1) as f64,
        diff,
    )
}

/// The golden tolerance: a mean of at most 1.0 and at most 0.5 % of channels over 8.
pub fn within_tolerance(mean: f64, frac_over_8: f64) -> bool {
    mean <= 1.0 && frac_over_8 <= 0.005
}
