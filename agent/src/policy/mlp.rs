//! One multi-layer perceptron as the policy file defines it: optional observation normaliser, dense layers with ELU
//! between them and a linear output layer. Construction validates everything, so a built `Mlp` is always runnable.

use super::bf16::round_bf16;
use super::error::PolicyError;
use super::kernel::{padded_width, Kernel, PackedLayer};

/// Largest layer width accepted; keeps size arithmetic far from overflow.
pub const MAX_WIDTH: usize = 1 << 16;

/// The activation between hidden layers (the output layer is always linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// ELU with α = 1, as in the paper.
    Elu,
}

/// Observation normalisation `clamp((x - mean) / std, -clip, clip)`; absent means identity (no clipping).
#[derive(Clone, Debug, PartialEq)]
pub struct Normaliser {
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    pub clip: f32,
}

/// A dense layer as stored in the file: `weights` is `[out][in]` row-major (burn's `Linear` weight transposed).
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    pub weights: Vec<f32>,
    pub bias: Vec<f32>,
}

/// A validated MLP, packed for inference.
#[derive(Clone, Debug)]
pub struct Mlp {
    name: String,
    widths: Vec<usize>,
    activation: Activation,
    normaliser: Option<Normaliser>,
    inv_std: Vec<f32>,
    layers: Vec<PackedLayer>,
}

impl Mlp {
    /// Builds an MLP with `widths = [input, hidden..., output]` and `widths.len() - 1` layers.
    pub fn new(
        name: impl Into<String>,
        widths: Vec<usize>,
        activation: Activation,
        normaliser: Option<Normaliser>,
        layers: Vec<Layer>,
    ) -> Result<Mlp, PolicyError> {
        let name = name.into();
        let invalid = |reason: String| PolicyError::InvalidNetwork {
            network: name.clone(),
            reason,
        };
        check_widths(&name, &widths)?;
        if layers.len() != widths.len() - 1 {
            return Err(invalid(format!(
                "widths {widths:?} need {} layers, found {}",
                widths.len() - 1,
                layers.len()
            )));
        }
        let mut inv_std = Vec::new();
        if let Some(norm) = &normaliser {
            let n = widths[0];
            if norm.mean.len() != n || norm.std.len() != n {
                return Err(invalid(format!(
                    "normaliser needs {n} means and stds, found {} and {}",
                    norm.mean.len(),
                    norm.std.len()
                )));
            }
            check_finite(&name, "normaliser.mean", &norm.mean)?;
            check_finite(&name, "normaliser.std", &norm.std)?;
            if let Some((i, s)) = norm.std.iter().enumerate().find(|(_, &s)| s <= 0.0) {
                return Err(invalid(format!(
                    "normaliser std[{i}] must be > 0, found {s}"
                )));
            }
            if !(norm.clip.is_finite() && norm.clip > 0.0) {
                return Err(invalid(format!(
                    "normaliser clip must be finite and > 0, found {}",
                    norm.clip
                )));
            }
            inv_std = norm.std.iter().map(|s| 1.0 / s).collect();
        }
        let mut packed = Vec::with_capacity(layers.len());
        for (l, layer) in layers.iter().enumerate() {
            let (n_in, n_out) = (widths[l], widths[l + 1]);
            if layer.weights.len() != n_in * n_out || layer.bias.len() != n_out {
                return Err(invalid(format!(
                    "layer {l} ({n_in} -> {n_out}) needs {} weights and {n_out} biases, found {} and {}",
                    n_in * n_out,
                    layer.weights.len(),
                    layer.bias.len()
                )));
            }
            check_finite(&name, &format!("layers[{l}].weights"), &layer.weights)?;
            check_finite(&name, &format!("layers[{l}].bias"), &layer.bias)?;
            packed.push(PackedLayer::pack(n_in, n_out, &layer.weights, &layer.bias));
        }
        Ok(Mlp {
            name,
            widths,
            activation,
            normaliser,
            inv_std,
            layers: packed,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether every weight is a bfloat16 number, so the AVX-512 and AVX2 kernels stream them at 16 bits (half the
    /// bytes).
    /// Biases and the normaliser stay f32 either way.
    pub fn has_bf16_weights(&self) -> bool {
        self.layers.iter().all(PackedLayer::has_bf16)
    }

    /// The same network with every weight rounded to the nearest bf16 number (biases and normaliser unchanged), for
    /// a policy trained in f32. Refused if a weight is beyond bf16's range.
    pub fn rounded_to_bf16(&self) -> Result<Mlp, PolicyError> {
        let layers = (0..self.depth())
            .filter_map(|l| self.layer(l))
            .map(|mut layer| {
                layer.weights.iter_mut().for_each(|w| *w = round_bf16(*w));
                layer
            })
            .collect();
        Mlp::new(
            self.name.clone(),
            self.widths.clone(),
            self.activation,
            self.normaliser.clone(),
            layers,
        )
    }

    /// `[input, hidden..., output]`.
    pub fn widths(&self) -> &[usize] {
        &self.widths
    }

    pub fn activation(&self) -> Activation {
        self.activation
    }

    pub fn normaliser(&self) -> Option<&Normaliser> {
        self.normaliser.as_ref()
    }

    pub fn input_dim(&self) -> usize {
        self.widths[0]
    }

    pub fn output_dim(&self) -> usize {
        self.widths[self.widths.len() - 1]
    }

    /// Number of dense layers.
    pub fn depth(&self) -> usize {
        self.layers.len()
    }

    /// Multiply-accumulates per inference.
    pub fn macs(&self) -> usize {
        self.widths.windows(2).map(|w| w[0] * w[1]).sum()
    }

    /// Layer `l` in file layout (`[out][in]` row-major); allocates, meant for export and inspection.
    pub fn layer(&self, l: usize) -> Option<Layer> {
        let packed = self.layers.get(l)?;
        let (n_in, n_out) = (packed.n_in(), packed.n_out());
        let weights = (0..n_out)
            .flat_map(|o| (0..n_in).map(move |i| (o, i)))
            .map(|(o, i)| packed.weight(o, i))
            .collect();
        Some(Layer {
            weights,
            bias: packed.bias().to_vec(),
        })
    }

    /// Widest scratch row any layer writes (padded outputs).
    pub(crate) fn scratch_width(&self) -> usize {
        self.widths[1..]
            .iter()
            .map(|&w| padded_width(w))
            .max()
            .unwrap_or(0)
    }

    /// Runs the network; `obs` must be `input_dim` long, buffers `scratch_width` long. Returns the outputs, which
    /// live in `a` or `b`.
    pub(crate) fn forward<'s>(
        &self,
        kernel: Kernel,
        obs: &[f32],
        input: &'s mut [f32],
        a: &'s mut [f32],
        b: &'s mut [f32],
    ) -> &'s [f32] {
        let n = self.input_dim();
        let input = &mut input[..n];
        match &self.normaliser {
            Some(norm) => {
                for (((v, &x), &m), &s) in
                    input.iter_mut().zip(obs).zip(&norm.mean).zip(&self.inv_std)
                {
                    // clamp keeps NaN, so a broken sensor is visible downstream instead of becoming ±clip.
                    *v = ((x - m) * s).clamp(-norm.clip, norm.clip);
                }
            }
            None => input.copy_from_slice(&obs[..n]),
        }
        let depth = self.layers.len();
        for (l, layer) in self.layers.iter().enumerate() {
            let elu = l + 1 < depth;
            match l {
                0 => layer.forward(kernel, input, a, elu),
                l if l % 2 == 1 => layer.forward(kernel, a, b, elu),
                _ => layer.forward(kernel, b, a, elu),
            }
        }
        let out: &'s [f32] = if depth % 2 == 1 { a } else { b };
        &out[..self.output_dim()]
    }
}

/// At least an input and an output width, each in `1..=MAX_WIDTH`; the error names `network` and the widths.
pub(crate) fn check_widths(network: &str, widths: &[usize]) -> Result<(), PolicyError> {
    let invalid = |reason: String| PolicyError::InvalidNetwork {
        network: network.to_string(),
        reason,
    };
    if widths.len() < 2 {
        return Err(invalid(format!(
            "widths need at least input and output, found {widths:?}"
        )));
    }
    if let Some(w) = widths.iter().find(|&&w| w == 0 || w > MAX_WIDTH) {
        return Err(invalid(format!(
            "every width must be in 1..={MAX_WIDTH}, found {w} in {widths:?}"
        )));
    }
    Ok(())
}

fn check_finite(network: &str, tensor: &str, values: &[f32]) -> Result<(), PolicyError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(PolicyError::NonFinite {
            network: network.to_string(),
            tensor: tensor.to_string(),
            index,
            value: values[index],
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_widths_name_the_network_and_the_width() {
        let e = check_widths("actor", &[45]).unwrap_err();
        assert!(matches!(&e, PolicyError::InvalidNetwork { network, .. } if network == "actor"));
        assert!(e.to_string().contains("found [45]"), "{e}");
        let e = check_widths("critic", &[45, 0, 1]).unwrap_err().to_string();
        assert!(
            e.contains("\"critic\"") && e.contains("found 0 in [45, 0, 1]"),
            "{e}"
        );
        assert!(check_widths("actor", &[45, MAX_WIDTH + 1]).is_err());
        assert!(check_widths("actor", &[45, MAX_WIDTH, 12]).is_ok());
    }
}
