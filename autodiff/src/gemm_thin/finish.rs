//! What a tile does to its sums as it stores them ([`Post`]): a dense
//! layer's bias and activation, or its backward mask, in place of a second
//! pass over C. The arithmetic is `ops::linear`'s `epilogue` and `mask`,
//! element by element; `avx512.rs` and `avx2.rs` each apply it on their lanes.

/// A dense layer's piecewise-linear activation, as [`Post`] applies it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Act {
    Identity,
    Relu,
    /// `z` for z > 0, else `α·z`.
    Leaky(f32),
}

/// What a tile does to its sums as it stores them, in place of a pass over
/// C afterwards: nothing; a dense layer's forward epilogue `act(c + b)`
/// (b a row of bias); or its backward mask `c ⊙ act′(y)` (y a matrix of
/// C's shape: the layer's output). Each is the element-wise arithmetic of
/// `ops::linear`'s `epilogue` and `mask`, so the bits are the same.
#[derive(Clone, Copy, Debug)]
pub enum Post {
    None,
    BiasAct { bias: *const f32, act: Act },
    Mask { y: *const f32, rsy: isize, act: Act },
}

impl Post {
    /// The same finish for the part of C from row `r`, column `j` on.
    ///
    /// # Safety
    /// The offset pointers must stay inside the bias or y they point into.
    pub(super) unsafe fn at(self, r: isize, j: usize) -> Post {
        match self {
            Post::None => Post::None,
            Post::BiasAct { bias, act } => Post::BiasAct { bias: bias.add(j), act },
            Post::Mask { y, rsy, act } => Post::Mask { y: y.offset(r * rsy).add(j), rsy, act },
        }
    }
}
