//! The attention mixer equals a naive softmax implementation of thesis eq. 3.2–3.4.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};
use tptf::blocks::{Attention, BlockConfig, TokenMixer};
use tptf::AttentionConfig;

/// `softmax(q k^T / √d_k) v` per head, written out: scores, max-shifted exponentials, row sums.
fn naive_attention(
    x: &Tensor,
    vars: &std::collections::HashMap<String, Tensor>,
    heads: i64,
) -> Tensor {
    let (r, c, dim) = (x.size()[1], x.size()[2], x.size()[3]);
    let dk = dim / heads;
    // [1, r, c, C] -> [N, C]
    let tokens = x.reshape([r * c, dim]);
    let qkv = tokens.matmul(&vars["att.qkv.weight"].tr()) + &vars["att.qkv.bias"];
    let mut outs = Vec::new();
    for h in 0..heads {
        let q = qkv.narrow(1, h * dk, dk);
        let k = qkv.narrow(1, dim + h * dk, dk);
        let v = qkv.narrow(1, 2 * dim + h * dk, dk);
        let scores = q.matmul(&k.tr()) / (dk as f64).sqrt();
        let shifted = &scores - scores.amax([1i64].as_slice(), true);
        let e = shifted.exp();
        let weights = &e / e.sum_dim_intlist([1i64].as_slice(), true, Kind::Float);
        outs.push(weights.matmul(&v));
    }
    // [N, C] -> [1, r, c, C]
    let concat = Tensor::cat(&outs, 1);
    (concat.matmul(&vars["att.proj.weight"].tr()) + &vars["att.proj.bias"]).reshape([1, r, c, dim])
}

#[test]
fn attention_equals_naive_softmax_attention() {
    let (vs, att, x) = tptf_core::testing::seeded(0, || {
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let block = BlockConfig { dim: 16, mlp_ratio: 1, grid: (3, 2) };
        let att = Attention::new(vs.root() / "att", &AttentionConfig { head_dim: 8 }, &block);
        let x = Tensor::randn([1, 3, 2, 16], (Kind::Float, tch::Device::Cpu));
        (vs, att, x)
    });
    let got = att.forward(&x);
    let want = naive_attention(&x, &vs.variables(), 2);
    assert_eq!(got.size(), [1, 3, 2, 16]);
    let err = (&got - &want).abs().max().double_value(&[]);
    assert!(err < 1e-5, "attention differs from the naive softmax by {err}");
}
