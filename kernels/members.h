// Member-wise access to the per-lane aggregates (states, parameters,
// metrics: structs whose leaves are all lanes, nested through aggregates
// such as Vec2). The kernels select, sum and transfer them leaf by leaf;
// reading them through a pointer to their first lane would be undefined
// behaviour, so the leaves are reached through structured bindings, in
// declaration order (which is their order in memory: StateElem indices
// count leaves in that order).
#pragma once

#include <array>
#include <cstddef>
#include <tuple>
#include <type_traits>
#include <utility>

namespace imr {

namespace members_detail {

// Converts to any member type, in unevaluated braces only: the largest
// count of them an aggregate accepts is its number of members.
struct any_member {
  template <class T>
  operator T() const;
};

template <class S, class... A>
consteval std::size_t count_members() {
  if constexpr (requires { S{A{}..., any_member{}}; })
    return count_members<S, A..., any_member>();
  else
    return sizeof...(A);
}

inline constexpr std::size_t kMaxMembers = 32;

// A tuple of references to the members of `s` (const if `s` is).
template <class S>
[[gnu::always_inline]] inline auto tie_members(S& s) {
  constexpr std::size_t n = count_members<std::remove_const_t<S>>();
  static_assert(n >= 1 && n <= kMaxMembers, "a per-lane aggregate has 1 to kMaxMembers members");
  if constexpr (n == 1) {
    auto& [m0] = s;
    return std::tie(m0);
  }
  else if constexpr (n == 2) {
    auto& [m0, m1] = s;
    return std::tie(m0, m1);
  }
  else if constexpr (n == 3) {
    auto& [m0, m1, m2] = s;
    return std::tie(m0, m1, m2);
  }
  else if constexpr (n == 4) {
    auto& [m0, m1, m2, m3] = s;
    return std::tie(m0, m1, m2, m3);
  }
  else if constexpr (n == 5) {
    auto& [m0, m1, m2, m3, m4] = s;
    return std::tie(m0, m1, m2, m3, m4);
  }
  else if constexpr (n == 6) {
    auto& [m0, m1, m2, m3, m4, m5] = s;
    return std::tie(m0, m1, m2, m3, m4, m5);
  }
  else if constexpr (n == 7) {
    auto& [m0, m1, m2, m3, m4, m5, m6] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6);
  }
  else if constexpr (n == 8) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7);
  }
  else if constexpr (n == 9) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8);
  }
  else if constexpr (n == 10) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9);
  }
  else if constexpr (n == 11) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10);
  }
  else if constexpr (n == 12) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11);
  }
  else if constexpr (n == 13) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12);
  }
  else if constexpr (n == 14) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13);
  }
  else if constexpr (n == 15) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14);
  }
  else if constexpr (n == 16) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15);
  }
  else if constexpr (n == 17) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16);
  }
  else if constexpr (n == 18) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17);
  }
  else if constexpr (n == 19) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18);
  }
  else if constexpr (n == 20) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19);
  }
  else if constexpr (n == 21) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20);
  }
  else if constexpr (n == 22) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21);
  }
  else if constexpr (n == 23) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22);
  }
  else if constexpr (n == 24) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23);
  }
  else if constexpr (n == 25) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24);
  }
  else if constexpr (n == 26) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25);
  }
  else if constexpr (n == 27) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26);
  }
  else if constexpr (n == 28) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27);
  }
  else if constexpr (n == 29) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28);
  }
  else if constexpr (n == 30) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28, m29] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28, m29);
  }
  else if constexpr (n == 31) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28, m29, m30] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28, m29, m30);
  }
  else if constexpr (n == 32) {
    auto& [m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28, m29, m30, m31] = s;
    return std::tie(m0, m1, m2, m3, m4, m5, m6, m7, m8, m9, m10, m11, m12, m13, m14, m15, m16, m17, m18, m19, m20, m21, m22, m23, m24, m25, m26, m27, m28, m29, m30, m31);
  }
}

template <class T>
inline constexpr bool is_branch = std::is_class_v<T> && std::is_aggregate_v<T>;

}  // namespace members_detail

// Calls f(leaf of s0, leaf of s...) for every leaf of s0, in declaration
// order, with the same leaf of each of the other aggregates (of the same
// shape, possibly another lane type: a struct of doubles beside its struct
// of lanes). A leaf is any member that is not itself an aggregate.
template <class F, class S0, class... S>
[[gnu::always_inline]] inline void for_each_leaf(F&& f, S0& s0, S&... s);

namespace members_detail {
template <std::size_t I, class F, class T0, class... T>
[[gnu::always_inline]] inline void visit_member(F& f, const T0& t0, const T&... ts) {
  for_each_leaf(f, std::get<I>(t0), std::get<I>(ts)...);
}
template <class F, std::size_t... I, class T0, class... T>
[[gnu::always_inline]] inline void visit_members(F& f, std::index_sequence<I...>, const T0& t0, const T&... ts) {
  (visit_member<I>(f, t0, ts...), ...);
}
}  // namespace members_detail

template <class F, class S0, class... S>
[[gnu::always_inline]] inline void for_each_leaf(F&& f, S0& s0, S&... s) {
  using T = std::remove_const_t<S0>;
  if constexpr (!members_detail::is_branch<T>) {
    f(s0, s...);
  } else {
    constexpr std::size_t n = members_detail::count_members<T>();
    static_assert(((members_detail::count_members<std::remove_const_t<S>>() == n) && ...),
                  "for_each_leaf visits aggregates of one shape");
    members_detail::visit_members(f, std::make_index_sequence<n>{}, members_detail::tie_members(s0),
                                  members_detail::tie_members(s)...);
  }
}

// A tuple of references to every leaf of `s`, in declaration order (a left
// fold over it adds the leaves in the order of memory).
template <class S>
[[gnu::always_inline]] inline auto leaves(S& s) {
  if constexpr (!members_detail::is_branch<std::remove_const_t<S>>)
    return std::tie(s);
  else
    return std::apply([](auto&... m) { return std::tuple_cat(leaves(m)...); }, members_detail::tie_members(s));
}

// The number of leaves of an aggregate.
template <class S>
consteval std::size_t leaf_count() {
  if constexpr (!members_detail::is_branch<S>) {
    return 1;
  } else {
    using Tie = decltype(members_detail::tie_members(std::declval<S&>()));
    return []<std::size_t... I>(std::index_sequence<I...>) {
      return (std::size_t{0} + ... + leaf_count<std::remove_cvref_t<std::tuple_element_t<I, Tie>>>());
    }(std::make_index_sequence<std::tuple_size_v<Tie>>{});
  }
}

// Pointers to the leaves of `s`, all of lane type L, in declaration order:
// element k of the result is the k-th leaf (a StateElem's `elem`).
template <class L, class S>
inline auto leaf_pointers(S& s) {
  using P = std::conditional_t<std::is_const_v<S>, const L*, L*>;
  constexpr std::size_t n = leaf_count<std::remove_const_t<S>>();
  // No padding: a leaf's index is then its offset over sizeof(L) (IMR_ELEM).
  static_assert(sizeof(S) == n * sizeof(L), "a per-lane aggregate holds lanes of type L only");
  std::array<P, n> out{};
  std::size_t k = 0;
  for_each_leaf(
      [&](auto& leaf) {
        static_assert(std::is_same_v<std::remove_cvref_t<decltype(leaf)>, L>, "every leaf is a lane of type L");
        out[k++] = &leaf;
      },
      s);
  return out;
}

}  // namespace imr
