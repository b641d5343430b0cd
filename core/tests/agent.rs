//! The agent's observation-to-action path.

use tptf_core::agent::to_input;
use tptf_episode::Heightmap;

#[test]
fn model_input_is_rgb_then_three_heights() {
    let (rows, cols) = (4, 3);
    let color: Vec<u8> = (0..rows * cols * 3).map(|i| i as u8).collect();
    let height: Vec<f32> = (0..rows * cols).map(|i| i as f32 * 0.001).collect();
    let x = to_input(&Heightmap { rows, cols, color: color.clone(), height: height.clone() });
    assert_eq!(x.size(), [6, rows as i64, cols as i64]);
    assert_eq!(x.kind(), tch::Kind::Float);
    for r in 0..rows {
        for c in 0..cols {
            let p = r * cols + c;
            for ch in 0..3 {
                let v = x.double_value(&[ch as i64, r as i64, c as i64]);
                assert_eq!(v, color[p * 3 + ch] as f64);
            }
            for ch in 3..6 {
                let v = x.double_value(&[ch, r as i64, c as i64]);
                assert_eq!(v as f32, height[p]);
            }
        }
    }
}
