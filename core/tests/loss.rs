//! The pixel × rotation cross-entropy.

use tch::{Kind, Tensor};
use tptf_core::loss::{cross_entropy, flat_index};
use tptf_episode::Pixel;

#[test]
fn loss_is_smallest_at_the_label_and_equals_log_softmax() {
    tch::manual_seed(3);
    let logits = Tensor::randn([4, 6, 5], (Kind::Float, tch::Device::Cpu));
    let label = flat_index(2, Pixel::new(3, 1), 6, 5);
    let _ = logits.view([-1]).get(label).fill_(8.0);
    let at = cross_entropy(&logits, label).double_value(&[]);
    for other in (0..120).filter(|&i| i != label) {
        assert!(cross_entropy(&logits, other).double_value(&[]) > at);
    }
    let lse = logits.exp().sum(Kind::Double).log().double_value(&[]);
    assert!((at - (lse - 8.0)).abs() < 1e-5);
}

#[test]
fn flat_index_follows_rotation_row_col_layout() {
    let logits = Tensor::zeros([3, 4, 5], (Kind::Float, tch::Device::Cpu));
    let _ = logits.get(2).get(1).get(4).fill_(1.0);
    let i = flat_index(2, Pixel::new(1, 4), 4, 5);
    assert_eq!(logits.view([-1]).argmax(0, false).int64_value(&[]), i);
}
