//! What the x86 lane types (`avx2`, `avx512`) write alike, as macros expanded in each: an
//! operator by its intrinsic, the lanes as an array, and the four ordered compares. Every
//! method they make is `#[inline(always)]`, so that it is compiled inside the kernel's
//! target features.

/// `impl $trait for $ty` by the intrinsic `$intrinsic` on the two registers.
macro_rules! binary {
    ($trait:ident, $method:ident, $intrinsic:ident, $ty:ident) => {
        impl $trait for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $method(self, other: $ty) -> $ty {
                // SAFETY: see the module documentation (its CPU feature is available).
                $ty(unsafe { $intrinsic(self.0, other.0) })
            }
        }
    };
}

/// `+`, `−`, `×` and `÷` of `$ty` by their intrinsics ([`binary`]).
macro_rules! arithmetic {
    ($ty:ident, $add:ident, $sub:ident, $mul:ident, $div:ident) => {
        binary!(Add, add, $add, $ty);
        binary!(Sub, sub, $sub, $ty);
        binary!(Mul, mul, $mul, $ty);
        binary!(Div, div, $div, $ty);
    };
}

/// `to_array` and `from_array` of `$ty`, `$n` lanes in a `$register`: bit casts, no
/// instruction (the kernel's cold paths run them outside its target features).
macro_rules! array_casts {
    ($ty:ident, $register:ty, $n:literal) => {
        impl $ty {
            #[inline(always)]
            fn to_array(self) -> [f64; $n] {
                // SAFETY: the register is `$n` f64: a bit cast.
                unsafe { std::mem::transmute::<$register, [f64; $n]>(self.0) }
            }
            #[inline(always)]
            fn from_array(lanes: [f64; $n]) -> $ty {
                // SAFETY: as in `to_array`.
                $ty(unsafe { std::mem::transmute::<[f64; $n], $register>(lanes) })
            }
        }
    };
}

/// Inside `impl Real for $ty`: the compare `$name` by the intrinsic `$compare` with the
/// predicate `$predicate`, giving a `$mask`.
macro_rules! compare {
    ($name:ident, $predicate:ident, $ty:ident, $mask:ident, $compare:ident) => {
        #[inline(always)]
        fn $name(self, other: $ty) -> $mask {
            // SAFETY: see the module documentation.
            $mask(unsafe { $compare::<$predicate>(self.0, other.0) })
        }
    };
}

/// Inside `impl Real for $ty`: `from_fn`, `lane` and `with_lane` through the lanes as an
/// array ([`array_casts`]), and the four ordered compares (false for NaN) by the intrinsic
/// `$compare`, giving a `$mask`.
macro_rules! lanes_and_compares {
    ($ty:ident, $mask:ident, $compare:ident) => {
        #[inline(always)]
        fn from_fn(f: impl FnMut(usize) -> f64) -> $ty {
            $ty::from_array(std::array::from_fn(f))
        }
        #[inline(always)]
        fn lane(self, i: usize) -> f64 {
            self.to_array()[i]
        }
        #[inline(always)]
        fn with_lane(self, i: usize, x: f64) -> $ty {
            let mut lanes = self.to_array();
            lanes[i] = x;
            $ty::from_array(lanes)
        }
        compare!(lt, _CMP_LT_OQ, $ty, $mask, $compare);
        compare!(le, _CMP_LE_OQ, $ty, $mask, $compare);
        compare!(gt, _CMP_GT_OQ, $ty, $mask, $compare);
        compare!(ge, _CMP_GE_OQ, $ty, $mask, $compare);
    };
}
