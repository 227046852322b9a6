#include "apps/exit_status.h"

#include <new>

#include "core/error.h"

namespace rivermetry {

ExitStatus ExitStatusFor(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const InputError& e) {
    return {1, std::string("input error: ") + e.what()};
  } catch (const InternalError& e) {  // before ProcessingError, its base
    return {3, std::string("internal error (a bug in rivermetry, not a problem of the input: please report it "
                           "with the command line and this message): ") +
                   e.what()};
  } catch (const ProcessingError& e) {
    return {2, std::string("processing error: ") + e.what()};
  } catch (const std::bad_alloc&) {
    return {2, "processing error: out of memory"};
  } catch (const std::exception& e) {
    return {2, std::string("processing error: ") + e.what()};
  } catch (...) {
    return {3, "internal error (a bug in rivermetry): an exception of unknown type"};
  }
}

}  // namespace rivermetry
