#pragma once
// Capacity growth with slack for arrays whose size drifts between neighbour-list rebuilds.
#include <cstddef>
#include <vector>

namespace rodpile {

/// Make v's capacity at least n, with 25% to spare when it has to grow. The pair arrays change
/// size a little at every rebuild; growing them to the exact size each time reallocates, and on a
/// virtual machine the page faults of fresh memory then cost more than the rebuild itself.
template <class T>
void reserve_with_slack(std::vector<T>& v, std::size_t n) {
  if (v.capacity() < n) v.reserve(n + n / 4);
}

/// v.resize(n) and v.assign(n, x), growing with slack.
template <class T>
void resize_with_slack(std::vector<T>& v, std::size_t n) {
  reserve_with_slack(v, n);
  v.resize(n);
}
template <class T>
void assign_with_slack(std::vector<T>& v, std::size_t n, const T& x) {
  reserve_with_slack(v, n);
  v.assign(n, x);
}

/// dst = src, keeping dst's capacity (with slack when it must grow).
template <class T>
void copy_with_slack(std::vector<T>& dst, const std::vector<T>& src) {
  reserve_with_slack(dst, src.size());
  dst.assign(src.begin(), src.end());
}

}  // namespace rodpile
