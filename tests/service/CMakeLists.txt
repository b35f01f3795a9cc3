# service tests: see server issue
