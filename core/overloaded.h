// `std::visit(Overloaded{[](int*) {...}, [](auto*) {...}}, value)`: one lambda per alternative of a variant.
#pragma once

namespace rivermetry {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

}  // namespace rivermetry
