// import_test: being written
