# peer/net: real sockets on 127.0.0.1 (and ::1), the fault injector on an injected clock.
membrane_test(net_transport_test SOURCES transport_test.cpp LIBS membrane::net LABELS unit)
# The tile exchange between two peers over real UDP on 127.0.0.1: raw, quantised with deltas, loss, hostile datagrams.
membrane_test(net_tile_exchange_test SOURCES tile_exchange_test.cpp LIBS membrane::net LABELS unit)
# The per-sender rate limit on an injected clock.
membrane_test(net_rate_limit_test SOURCES rate_limit_test.cpp LIBS membrane::net LABELS unit)
