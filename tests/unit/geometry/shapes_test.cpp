// shapes_test: being written
