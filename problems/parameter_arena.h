// The storage of the joint problem's parameter blocks: one buffer, the
// blocks in the order the problem creates them.
//
// Why one buffer: ceres::Covariance orders the columns of the Jacobian it
// factors by the parameter blocks' addresses (covariance_impl.cc sorts the
// active blocks by pointer). With the blocks in std::map nodes their
// addresses, and so the column order, followed the allocator's history: the
// same session refined in the tool and inside a longer-running process
// differed by about 1e-8 relative (the round-off of a different column
// order, carried through the variance-component iterations and the
// solver's stopping test). In one buffer the address order is the creation
// order, so the same observations and options give the same bits whatever
// ran before in the process.
#pragma once

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>

namespace touchcal {

// A view of N doubles in a ParameterArena (null until assigned from one).
template <int N>
class Block {
 public:
  Block() = default;
  double* data() { return p_; }
  const double* data() const { return p_; }
  double& operator[](int k) { return p_[k]; }
  double operator[](int k) const { return p_[k]; }
  static constexpr int size() { return N; }

 private:
  friend class ParameterArena;
  explicit Block(double* p) : p_(p) {}
  double* p_ = nullptr;
};

class ParameterArena {
 public:
  explicit ParameterArena(size_t capacity)
      : buffer_(new double[capacity]()), capacity_(capacity) {}

  // The next N doubles, zero (a pose block is set by the caller).
  template <int N>
  Block<N> New() {
    if (used_ + N > capacity_)
      throw std::logic_error("ParameterArena: capacity " +
                             std::to_string(capacity_) +
                             " exceeded (the problem's block count estimate "
                             "is wrong)");
    double* p = buffer_.get() + used_;
    used_ += N;
    return Block<N>(p);
  }

 private:
  std::unique_ptr<double[]> buffer_;
  size_t capacity_ = 0;
  size_t used_ = 0;
};

}  // namespace touchcal
