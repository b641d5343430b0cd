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

#[test]
fn a_label_outside_its_map_is_an_error_naming_it_not_an_index_panic() {
    use tptf_core::decode::Labels;
    use tptf_core::model::Logits;
    use tptf_core::train::logit_losses;
    use tptf_core::CoreError;
    let opts = (Kind::Float, tch::Device::Cpu);
    let logits = Logits {
        pick: Tensor::zeros([1, 6, 5], opts),
        place: Tensor::zeros([4, 6, 5], opts),
        pick_pixel: Pixel::new(1, 1),
    };
    let ok = Labels { pick: Pixel::new(1, 1), place: Pixel::new(5, 4), rotation: 3 };
    let (pick, place) = logit_losses(&logits, &ok).unwrap();
    assert!((pick.double_value(&[]) - 30f64.ln()).abs() < 1e-5);
    assert!((place.double_value(&[]) - 120f64.ln()).abs() < 1e-5);
    let rotation = Labels { rotation: 4, ..ok };
    let err = logit_losses(&logits, &rotation).unwrap_err();
    assert!(matches!(err, CoreError::RotationOutOfRange { rotation: 4, n_rotations: 4 }), "{err}");
    assert!(err.to_string().contains("rotation label 4"), "{err}");
    let place = Labels { place: Pixel::new(6, 0), ..ok };
    let err = logit_losses(&logits, &place).unwrap_err();
    assert!(matches!(err, CoreError::PixelOutOfRange { row: 6, height: 6, .. }), "{err}");
}
