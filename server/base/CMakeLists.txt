# The bottom layer: what every other module may use (logging, the encoded image that the pipeline
# makes and the network layer sends). No dependency but the standard library.
rovdepth_module(base
  SOURCES log.cpp
  DEPS Threads::Threads)
