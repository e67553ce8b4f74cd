//! A struct of lanes and its columns: every field's lanes as one aligned array in memory, so
//! that one lane is read or written as a scalar struct, and the loop reads the whole struct
//! back as vectors.

use crate::model::lanes::MAX_LANES;

/// Declares a struct of lanes `Name<V>` and its columns `Name<Columns>`: every field's lanes
/// as an array in memory, where one lane is read or written as a scalar struct without a
/// round trip through a vector (`from_columns`, `columns`, `column`, `set_column`,
/// `copy_column`).
macro_rules! lane_struct {
    ($(#[$meta:meta])* $name:ident { $($(#[$field_meta:meta])* $field:ident),* $(,)? }) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, Default)]
        pub(crate) struct $name<V> {
            $($(#[$field_meta])* pub(crate) $field: V,)*
        }

        impl<V: $crate::model::lanes::Real> $name<V> {
            /// The lanes from their columns.
            #[inline(always)]
            pub(crate) fn from_columns(columns: &$name<$crate::model::kernel::layout::Columns>) -> $name<V> {
                $name { $($field: V::from_fn(|i| columns.$field[i]),)* }
            }

            /// The lanes as columns (past `V::LANES`, copies of the last lane).
            #[allow(dead_code, reason = "not every lane struct is read lane by lane")]
            #[inline(always)]
            pub(crate) fn columns(&self) -> $name<$crate::model::kernel::layout::Columns> {
                $name {
                    $($field: $crate::model::kernel::layout::Columns(std::array::from_fn(|i| self.$field.lane(i.min(V::LANES - 1)))),)*
                }
            }
        }

        impl $name<$crate::model::kernel::layout::Columns> {
            /// Lane `i` as a scalar struct.
            #[allow(dead_code, reason = "not every lane struct is read lane by lane")]
            #[inline(always)]
            pub(crate) fn column(&self, i: usize) -> $name<f64> {
                $name { $($field: self.$field[i],)* }
            }

            /// Replace lane `i`.
            #[inline(always)]
            pub(crate) fn set_column(&mut self, i: usize, value: &$name<f64>) {
                $(self.$field[i] = value.$field;)*
            }

            /// Make lane `to` a copy of lane `from`.
            #[inline(always)]
            pub(crate) fn copy_column(&mut self, to: usize, from: usize) {
                $(self.$field[to] = self.$field[from];)*
            }
        }
    };
}
pub(super) use lane_struct;

/// One field's lanes in memory (see [`lane_struct`]), aligned so that no group of lanes
/// read as a vector straddles a cache line.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(crate) struct Columns(pub(crate) [f64; MAX_LANES]);

impl std::ops::Index<usize> for Columns {
    type Output = f64;
    #[inline(always)]
    fn index(&self, i: usize) -> &f64 {
        &self.0[i]
    }
}

impl std::ops::IndexMut<usize> for Columns {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        &mut self.0[i]
    }
}
