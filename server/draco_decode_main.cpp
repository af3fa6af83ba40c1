// deformd-decode: decodes one Draco buffer (stdin) for deformd, inside the limits deformd sets.
#include "server/draco_sandbox.h"

int main() {
  return deform::server::decoder_main();
}
