// import: being written
