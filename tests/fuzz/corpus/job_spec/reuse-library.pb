

domains/office
jreq-1