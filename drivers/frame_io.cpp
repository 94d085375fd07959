#include "drivers/frame_io.hpp"

namespace drivers {

void FrameDecoder::reset() {
  dropped_before_reset_ += dec_.bytes_dropped;
  wire_decoder_init(&dec_);
}

}  // namespace drivers
